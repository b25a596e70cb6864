"""Import the Snapir A-KIT sea data (shared/data/snapir_akit: TrajectoryK folders of DVL and GT CSV files).

    python -m auvsim.importers.snapir --root ../shared/data/snapir_akit --out data/snapir.h5

A thin layer over the CSV importer (auvsim.importers.csv) with the shipped
mapping importers/mappings/snapir_akit.toml; how a recording becomes a
trajectory (frames, labels, plausibility checks) is auvsim.importers.recording.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from auvsim import console
from auvsim.importers.csv import import_csv_recordings
from auvsim.importers.mapping import MappingError
from auvsim.importers.recording import RecordingError, add_split_options, parse_ranges


def import_snapir(root, out, train="1-7", val="", test="8-10", overwrite: bool = False, force: bool = False) -> dict:
    """Import Snapir A-KIT trajectories (folders TrajectoryK) with the given split, through the
    shipped mapping importers/mappings/snapir_akit.toml; ids snapir01 ... by folder number."""
    root = Path(root)
    if not root.is_dir():
        raise RecordingError(f"--root {root}: no such directory")
    if not (parse_ranges(train) or parse_ranges(val) or parse_ranges(test)):
        raise RecordingError("--train, --val and --test select no trajectories")
    try:
        return import_csv_recordings(
            [root],
            "snapir_akit",
            out,
            train,
            val,
            test,
            overwrite,
            ids=lambda k, rid: f"snapir{int(rid.removeprefix('Trajectory')):02d}",
            source={"name": "snapir_akit", "vehicle": "snapir", "root": str(root)},
            force=force,
        )
    except MappingError as exc:
        raise RecordingError(str(exc)) from None


def main(argv=None) -> int:
    ap = console.parser(prog="auvsim import snapir", description="Import Snapir A-KIT sea data.")
    ap.add_argument("--root", default="../shared/data/snapir_akit")
    ap.add_argument("--out", required=True)
    add_split_options(ap, "trajectories", train="1-7", test="8-10")
    args = ap.parse_args(argv)
    try:
        print(
            json.dumps(
                import_snapir(args.root, args.out, args.train, args.val, args.test, args.overwrite, args.force),
                indent=2,
            )
        )
    except RecordingError as exc:
        return console.error("auvsim import snapir", exc)
    return 0


if __name__ == "__main__":
    sys.exit(main())
