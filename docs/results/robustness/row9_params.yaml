# robustness row 9: MuJoCo: shipped plant (noise on)
{}
