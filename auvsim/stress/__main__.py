"""`python -m auvsim.stress` runs the stress harness (auvsim.stress.run)."""

import sys

from auvsim.stress.run import main

sys.exit(main())
