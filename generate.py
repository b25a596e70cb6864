#!/usr/bin/env python3
"""Generate an auvsim HDF5 dataset: python generate.py --preset quick --out data/quick.h5

Options: --preset NAME | --config FILE.toml, overrides --trajectories, --duration,
--seed, --workers, --vehicle and --set section.key=value (repeatable), --scheduler
ADDRESS for a Dask cluster, --resume to continue an interrupted run, --overwrite.
"""

import sys

from auvsim.data.generate_cli import main

if __name__ == "__main__":
    sys.exit(main())
