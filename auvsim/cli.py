"""The `auvsim` command: one entry point for every stage of the pipeline.

    auvsim generate --preset quick --out data/quick.h5      synthetic dataset (generate.py)
    auvsim generate --mission m.toml --vehicle my.xml --out X.h5   your missions and vehicle file
    auvsim import snapir --out data/snapir.h5                sea data (Snapir A-KIT layout)
    auvsim import pd0 FILE.000 --out X.h5 [--reference nav.csv --mapping map.toml]   RDI PD0 DVL logs
    auvsim import csv DIR --mapping map.toml --out X.h5      CSV logs through a column mapping
    auvsim import rosbag BAG --mapping map.toml --out X.h5   ROS 1/2 bags (DVL, Odometry, Imu, depth topics)
    auvsim validate remus100_fossen                          open-loop validation figures (JSON)
    auvsim vehicle new my_auv --length-m 2.5 --diameter-m 0.3 --out vehicles/   a vehicle folder from dimensions
    auvsim calibrate --data data/snapir.h5 --trajectories 1-7 --out out/cal
    auvsim align --data data/snapir.h5 --calibration out/cal/calibration.json --out data/snapir_aligned.h5
    auvsim train pretrain|finetune ...                       CNN-LSTM training
    auvsim evaluate --model CKPT|ls:N|zero --data FILE --split test
    auvsim experiments run|report ...                        the docs' experiments
    auvsim stress --out out/stress [--grid navigation]       stress-test harness (grids: default, overnight, navigation)
    auvsim navigate --data X.h5 --out DIR [--estimator ls:4]  the INS/DVL EKF over a dataset with IMU data
    auvsim demo --out out/pipeline                           the main job, end to end
    auvsim render --preset quick --duration 60 --out m.mp4   mission video (MUJOCO_GL=egl)
    auvsim figures --data X.h5 --trajectory 000000 --out DIR  3-D track, beam footprints, DVL timeline

`auvsim --version` prints the version; `auvsim COMMAND --help` shows each command's options and defaults; every
command takes -v (more messages) and -q (warnings only, no progress display).
The `python -m` entry points (auvsim.dynamics.validate, auvsim.calibration.dvl,
auvsim.stress, auvsim.training, ...) remain as aliases.
"""

from __future__ import annotations

import importlib
import sys


def _run(module: str, argv, prefix=()):
    try:
        mod = importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if module.startswith("experiments.") and exc.name == "experiments":
            from auvsim import console

            return console.error(
                "auvsim", f"{module} is one of the tools that write docs/; it runs from a checkout of the repository"
            )
        raise
    return mod.main(list(prefix) + list(argv))


COMMANDS = {
    "generate": ("auvsim.data.generate_cli", ()),
    "validate": ("auvsim.dynamics.validate", ()),
    "vehicle": ("auvsim.dynamics.new_vehicle", ()),
    "calibrate": ("auvsim.calibration.dvl", ()),
    "align": ("auvsim.importers.align", ()),
    "stress": ("auvsim.stress.run", ()),
    "navigate": ("auvsim.navigation.navigate", ()),
    "train": ("auvsim.training.cli", ()),
    "evaluate": ("auvsim.training.cli", ("evaluate",)),
    "experiments": ("experiments.paper_split", ()),
    "statistics": ("auvsim.data.statistics", ()),
    "demo": ("auvsim.training.pipeline", ()),
    "render": ("auvsim.pictures.render", ()),
    "figures": ("auvsim.pictures.figures", ()),
}
IMPORTERS = {
    "snapir": "auvsim.importers.snapir",
    "pd0": "auvsim.importers.pd0",
    "csv": "auvsim.importers.csv",
    "rosbag": "auvsim.importers.rosbag",
}


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0 if argv else 2
    if argv[0] in ("--version", "-V"):
        from auvsim import __version__

        print(f"auvsim {__version__}")
        return 0
    cmd, rest = argv[0], argv[1:]
    if cmd == "import":
        if not rest or rest[0] not in IMPORTERS:
            print(
                f"auvsim import: error: give a format, one of {sorted(IMPORTERS)} "
                f"(e.g. auvsim import snapir --out data/snapir.h5)",
                file=sys.stderr,
            )
            return 2
        return _run(IMPORTERS[rest[0]], rest[1:]) or 0
    if cmd not in COMMANDS:
        print(
            f"auvsim: error: unknown command {cmd!r} (commands: {', '.join(sorted([*COMMANDS, 'import']))})",
            file=sys.stderr,
        )
        return 2
    module, prefix = COMMANDS[cmd]
    try:
        return _run(module, rest, prefix) or 0
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM (console.Terminated), not handled by the command
        from auvsim import console

        what, code = console.stopped(exc)
        print(f"auvsim {cmd}: {what}", file=sys.stderr)
        return code


if __name__ == "__main__":
    sys.exit(main())
