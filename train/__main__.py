"""python -m train {pretrain,finetune,evaluate} — see train/cli.py."""

import sys

from train.cli import main

sys.exit(main())
