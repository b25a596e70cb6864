"""The design card's train/: an entry to auvsim.training, where training lives (installed with the package).

    python -m train pretrain|finetune|evaluate ...   # the same as python -m auvsim.training ...

The tools that write the reports in docs/ (experiments, cross-validation, regime folds) are in
experiments/.
"""
