"""Clean folds: the synthetic set rebuilt for each fold from that fold's training trajectories only.

    python -m experiments.clean_fold 9-10        # one fold; writes runs/clean/f9-10/ and data/clean_9-10.h5

For the fold's eight training trajectories: the DVL calibration (auvsim.calibration.dvl --randomise),
the Snapir hull/rudder/fin-rate/fin-drag fit to their kinematics (auvsim.calibration.kinematics, a
2 x 2 x 2 x 2 grid around the full fit's values), a 40-trajectory `snapir_calibrated` set with that DVL section and
that vehicle, then `experiments.crossval run` on that fold alone (seed 0, sim-only and fine-tuned CNN-LSTM
and hybrid). The fold's test trajectories are used for nothing but the final scores, so these
numbers are free of the tuning on Snapir 1-7 that a synthetic set shared by all folds has.
"""

import json
import sys
from pathlib import Path

from auvsim import tomlio
from auvsim.calibration import dvl as calibrate
from auvsim.calibration import kinematics as kinematics_fit
from auvsim.calibration.kinematics import candidate_xml
from auvsim.data import generate_cli as cli_generate
from auvsim.vehicles.loader import resolve_vehicle_path

from . import crossval

RUDDER0 = ["1.13154", "0.5", "-2.75"]  # the rudder the full fit scaled (docs/snapir_fit): the scale applies to it


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    a, b = map(int, argv[0].split("-"))
    train = [k for k in range(1, 11) if k not in (a, b)]
    spec = ",".join(map(str, train))
    out = Path(f"runs/clean/f{a}-{b}")
    out.mkdir(parents=True, exist_ok=True)

    def run(tool, args):
        shown = "python generate.py" if tool is cli_generate else f"python -m {tool.__name__}"
        print(f"{shown} {' '.join(args)}", flush=True)  # the equivalent command
        if tool.main(args) != 0:
            raise SystemExit(f"clean_fold: {tool.__name__} failed (see its message above)")

    run(calibrate, ["--data", "data/snapir.h5", "--trajectories", spec, "--out", str(out / "cal"), "--randomise"])
    run(
        kinematics_fit,
        [
            "fit",
            "--sea",
            "data/snapir.h5",
            "--trajectories",
            spec,
            "--check",
            f"{a},{b}",
            "--out",
            str(out / "fit"),
            "--rudder0",
            *RUDDER0,
            "--grid",
            "1.5,2",
            "0.9,1",
            "5,10",
            "0.5,1",
        ],
    )
    params = json.loads((out / "fit" / "fit.json").read_text())["params"]
    base = resolve_vehicle_path("snapir_a18d").read_text()
    veh = out / "snapir_fold.xml"
    veh.write_text(candidate_xml(base, params, [float(x) for x in RUDDER0]))
    dvl = tomlio.loads((out / "cal" / "dvl.toml").read_text())["dvl"]
    sets = [f"dvl.{k}={json.dumps(v)}" for k, v in dvl.items()]
    cmd = [
        "--preset",
        "snapir_calibrated",
        "--out",
        f"data/clean_{a}-{b}.h5",
        "--workers",
        "2",
        "--overwrite",
        "--quiet",
        "--vehicle",
        str(veh),
    ]
    for s_ in sets:
        cmd += ["--set", s_]
    run(cli_generate, cmd)
    run(
        crossval,
        [
            "run",
            "--synthetic",
            f"data/clean_{a}-{b}.h5",
            "--sea",
            "data/snapir.h5",
            "--out",
            str(out / "cv"),
            "--label",
            "vdot_b",
            "--seeds",
            "0",
            "--folds",
            f"{a}-{b}",
            "--skip-sea-only",
        ],
    )
    print("done", a, b, params, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
