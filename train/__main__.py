"""python -m train ...: auvsim.training's command line (auvsim/training/cli.py)."""

import sys

from auvsim.training.cli import main

sys.exit(main())
