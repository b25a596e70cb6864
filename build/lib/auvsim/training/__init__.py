"""Training and evaluation of acceleration estimators (pre-train on synthetic, fine-tune on sea data).

Not yet implemented: see the estimators/training issue.
"""
