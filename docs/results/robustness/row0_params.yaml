# robustness row 0: shipped world (noise on)
{}
