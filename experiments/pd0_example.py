"""Worked example, PD0 file to trained and evaluated estimator; writes docs/real_data.md.

    python -m experiments.pd0_example --out runs/pd0_example --write docs/real_data.md

A user with their own vehicle has PD0 files from the DVL and a reference
navigation log. To show every step on files anyone can make, the example
writes them from a simulated dataset (the Snapir model, `paper` preset, the DVL's
noise and dropouts as simulated), then uses only the user's commands: import the
PD0 files with their reference navigation, train a CNN-LSTM, evaluate it beside
least squares and the zero predictor on held-out files. Each command below is
what the tool ran, in process, in this order.
"""

from __future__ import annotations

import json
import shlex
import sys
import time
from pathlib import Path

from auvsim import console
from auvsim.cli import main as auvsim


def run(cmd: list[str], log: list) -> None:
    t0 = time.perf_counter()
    rc = auvsim(cmd)
    log.append((" ".join(["auvsim", *map(shlex.quote, cmd)]), time.perf_counter() - t0))
    if rc:
        raise SystemExit(f"step failed (exit {rc}): {log[-1][0]}")


def main(argv=None) -> int:
    ap = console.parser(prog="python -m experiments.pd0_example", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="runs/pd0_example")
    ap.add_argument("--write", help="write the report (e.g. docs/real_data.md)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    log: list = []
    synth = out / "vehicle_logs.h5"
    run(
        [
            "generate",
            "--preset",
            "paper",
            "--trajectories",
            "10",
            "--duration",
            "400",
            "--seed",
            str(args.seed),
            "--out",
            str(synth),
            "--overwrite",
            "--quiet",
        ],
        log,
    )
    from auvsim.importers.pd0_writer import main as export

    ids = [f"{k:06d}" for k in range(10)]
    t0 = time.perf_counter()
    if export(["--data", str(synth), "--trajectory", *ids, "--out", str(out / "logs")]):
        raise SystemExit("export failed")
    log.append(
        (
            f"python -m auvsim.importers.pd0_writer --data {synth} --trajectory {' '.join(ids)} --out {out / 'logs'}",
            time.perf_counter() - t0,
        )
    )
    pd0 = [str(out / "logs" / f"{i}.000") for i in ids]
    nav = [str(out / "logs" / f"{i}_nav.csv") for i in ids]
    data = out / "imported.h5"
    run(
        [
            "import",
            "pd0",
            *pd0,
            "--reference",
            *nav,
            "--mapping",
            str(out / "logs" / "nav_mapping.toml"),
            "--train",
            "1-6",
            "--val",
            "7",
            "--test",
            "8-10",
            "--out",
            str(data),
            "--overwrite",
        ],
        log,
    )
    run(
        [
            "train",
            "pretrain",
            "--data",
            str(data),
            "--out",
            str(out / "cnn"),
            "--label",
            "vdot_b",
            "--label-source",
            "stored",
            "--seed",
            str(args.seed),
            "--epochs",
            "30",
            "--quiet",
            "--overwrite",
        ],
        log,
    )
    run(
        [
            "evaluate",
            "--model",
            str(out / "cnn" / "model.pt"),
            "--model",
            "ls:3",
            "--data",
            str(data),
            "--split",
            "test",
            "--label",
            "vdot_b",
            "--label-source",
            "stored",
            "--out",
            str(out / "eval"),
        ],
        log,
    )
    res = json.loads((out / "eval" / "results.json").read_text())
    if args.write:
        Path(args.write).write_text(report(log, res, data))
        print(f"wrote {args.write}")
    return 0


def report(log, res, data) -> str:
    from auvsim.data.reader import open_dataset

    with open_dataset(data) as ds:
        first = ds.attrs(ds.trajectories()[0])
    rows = [
        f"| {name} | {r['rmse']:.4f} | {' / '.join(f'{x:.4f}' for x in r['rmse_xyz'])} | {r['availability']:.2f} |"
        for name, r in res["results"].items()
    ]
    lines = [
        "# From a PD0 file to a trained and evaluated estimator",
        "",
        "Written by `python -m experiments.pd0_example --out runs/pd0_example --write docs/real_data.md`",
        "(about a minute on 2 cores). The PD0 files and navigation logs are written from a simulated",
        "dataset so that anyone can repeat every step; with your own vehicle, start at step 3 with",
        "your files and a mapping for your navigation log (`auvsim/importers/mapping.py` documents the",
        "format; `auvsim/importers/mappings/snapir_akit.toml` is a complete example).",
        "",
        "## The commands, as run",
        "",
    ]
    for k, (cmd, dt) in enumerate(log, start=1):
        lines += [f"{k}. ({dt:.1f} s)", "", "   ```", f"   {cmd}", "   ```", ""]
    lines += [
        "## What the import recorded",
        "",
        f"Per trajectory, attributes such as `coord_sys` = `{first['coord_sys']}`, `time_source` = "
        f"`{first['time_source']}`, `start_time_utc` = `{first['start_time_utc']}`, `inst_to_dvl` = "
        f"`{first['inst_to_dvl']}`, and the reader's notes: `{first['notes']}`.",
        "Beam coordinates are solved to the instrument frame by least squares over the valid beams",
        "(3 or 4), the instrument frame mapped to the DVL frame with `--inst-to-dvl` (default: beam 3",
        "forward, downward-looking), the DVL frame to body FRD with `--mounting-rpy-deg`. The labels are",
        "central differences of the reference navigation at its own rate (here 100 Hz), interpolated to",
        "the pings, as for the Snapir import; `--label-source stored` uses them as imported.",
        "",
        "## Test files 8-10, label vdot_b (body FRD, m/s²)",
        "",
        f"{res['windows']} windows of {res['window_length']} pings; RMSE in m/s², availability = share of windows "
        "with an estimate.",
        "",
        "| estimator | RMSE | RMSE x / y / z | availability |",
        "| --- | --- | --- | --- |",
        *rows,
        "",
        *(
            [
                f"Here the zero predictor ({res['results']['zero']['rmse']:.4f}) beats least squares over 3 pings "
                f"({res['results']['ls3']['rmse']:.4f}): differencing three pings with 0.02 m/s noise at 1 Hz adds "
                "more error than these missions' accelerations hold.",
                "",
            ]
            if res["results"]["zero"]["rmse"] < res["results"]["ls3"]["rmse"]
            else []
        ),
        "The CNN-LSTM here is trained on 6 simulated files only (about 2,400 windows), with no synthetic",
        "pre-training; it shows the path, not the method's best number (docs/main_job.md and",
        "docs/experiments_protocols.md measure that on sea data).",
        "",
        "## Real PD0 files",
        "",
        "The reader is tested against dolfyn (MHKiT 1.1.2) on the RDI files in `../shared/data/pd0`",
        "(tests/importers/test_pd0.py): ensemble numbers, times, attitude, bottom-track velocity, range,",
        "correlation, amplitude and percent good are equal to dolfyn's reading, and the earth-to-",
        "instrument rotation equals dolfyn's. `auvsim import pd0 ../shared/data/pd0/RDI_withBT.000 --out",
        "bt.h5` imports the real file as DVL data only (no reference navigation ships with it); the two",
        "files without bottom track are refused by name.",
        "",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
