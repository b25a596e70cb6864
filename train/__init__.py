"""Training and evaluation of acceleration estimators (pre-train on synthetic, fine-tune on sea data).

Training (loop, data, hybrid), evaluation and the documented experiments (experiments, crossval,
statistics, preset_comparison, clean_fold); `pipeline` is the main job (`auvsim demo`). Installed as
`auvsim.training`; in a checkout it is the top-level `train` package (`python -m train`).
"""
