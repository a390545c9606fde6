# robustness row 5: slip 3 mm, bias 1 mm per touchdown
{}
