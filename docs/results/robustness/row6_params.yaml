# robustness row 6: start yaw 3 deg, 1 cm into the gap
{}
