# robustness row 7: plant links +2 mm, hips +3 mm
{}
