"""The obstacle pipeline: row gate and sums, row solver, de-rotation and de-translation with the threshold, spatial majority, temporal vote, and its stage top."""
