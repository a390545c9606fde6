# robustness row 11: MuJoCo: camera pitch +0.5 deg, height +3 mm after calibration
{}
