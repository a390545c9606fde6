# robustness row 12: MuJoCo: start yaw 3 deg, 1 cm into the gap, plant links +2 mm, hips +3 mm
{}
