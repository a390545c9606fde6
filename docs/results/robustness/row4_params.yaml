# robustness row 4: camera pitch +0.5 deg, height +3 mm after calibration
{}
