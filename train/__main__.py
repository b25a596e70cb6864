"""python -m train {pretrain,finetune,evaluate} in a checkout, python -m auvsim.training ... when
installed (train/ installs as auvsim.training) — see cli.py."""

import sys

from .cli import main

sys.exit(main())
