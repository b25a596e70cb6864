"""python -m auvsim.training {pretrain,finetune,evaluate} (cli.py)."""

import sys

from .cli import main

sys.exit(main())
