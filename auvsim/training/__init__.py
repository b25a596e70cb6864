"""Training and evaluation of acceleration estimators: pre-train on synthetic data, fine-tune on sea data.

loop (the training loop, learning rate by validation), data (windows, splits, augmentation),
hybrid (least squares + a learned correction), evaluate (scores beside least squares and the zero
predictor, on the same windows), recipe (the main job's training recipe and both scoring protocols),
pipeline (the main job end to end: `auvsim demo`, `make demo`), cli (`auvsim train`,
`python -m auvsim.training`). The tools that write the reports in docs/ are in experiments/ (a
checkout); the top-level train/ is the design card's entry to this package.
"""
