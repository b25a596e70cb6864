"""Leave-one-regime-out folds on Snapir 1-10: `python -m experiments.regime_folds run --out runs/regimes --seeds 0`.

    python -m experiments.regime_folds run --out runs/regimes --seeds 0 1 2 [--sea ../shared/data/snapir_akit]
    python -m experiments.regime_folds report --out runs/regimes --write docs/regime_folds.md

Regimes are defined from the recordings themselves by rules fixed in REGIMES (turning
intensity, nearness to the surface, vertical-acceleration energy, DVL lead), each a set of
whole 400 s trajectories; a trajectory may belong to several. Each fold tests on one regime
and trains on every other trajectory of 1-10 (the last 20 % of each for validation), so
the regime is unseen in training, in validation and in the synthetic set: per fold the
synthetic set is rebuilt from the fold's training trajectories only — the `snapir_calibrated`
preset with its [dvl] section from `auvsim calibrate --randomise` of those trajectories and
(unless --no-refit-vehicle) the Snapir hull/rudder/fin fit (auvsim.calibration.kinematics, a
2 x 2 x 2 x 2 grid, FIT_TRAJECTORIES simulated per candidate) to their kinematics;
TRAJECTORIES x 400 s. Then the main job's recipe (auvsim/training/recipe.py) for both
protocols side by side: as recorded, and aligned (each trajectory's DVL moved by its own
calibrated latency, auvsim align; the synthetic set by its known latencies). Every fold
reports zero, least squares with its window chosen on the fold's training trajectories, the
oracle window (chosen on the fold's test trajectories), the sim-only and sea-only models,
and the fine-tuned CNN-LSTM and hybrid, all on the same windows. Sea data is imported
into a temporary folder per run and removed after it.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from auvsim import console, jsonio, tomlio
from auvsim.calibration import kinematics
from auvsim.calibration.dvl import calibrate
from auvsim.data.config import load_preset, validate_config
from auvsim.data.generate import generate
from auvsim.data.reader import open_dataset
from auvsim.importers.align import align_dataset
from auvsim.importers.snapir import import_snapir
from auvsim.training.recipe import PROTOCOLS, ROWS, row_key, run_protocols
from auvsim.vehicles.loader import resolve_vehicle_path

LOG = console.logger("regimes")
DEFAULT_SEA = Path(__file__).resolve().parents[2] / "shared" / "data" / "snapir_akit"
SEA = range(1, 11)
#: synthetic trajectories per fold (400 s each), and per candidate of the vehicle fit (20 in the full fit)
TRAJECTORIES = 16
FIT_TRAJECTORIES = 8
#: regime name -> (feature, comparison, threshold, what it means); fixed before any model is scored
REGIMES = {
    "hard turning": ("yaw_rate_p90_degps", ">", 9.0, "90th percentile of the absolute yaw rate above 9 deg/s"),
    "shallow": ("depth_mean_m", "<", 12.0, "mean depth below 12 m (nearer the surface and its waves)"),
    "heave": ("vdot_z_std_mps2", ">", 0.03, "vertical acceleration std above 0.03 m/s²"),
    "short DVL lead": ("dvl_lead_s", "<", 1.0, "the DVL leads its labels by less than 1 s"),
}
RUDDER0 = ["1.13154", "0.5", "-2.75"]  # the full fit's rudder (snapir-fit-2), the grid's centre


def features(sea_path, cal: dict) -> dict:
    """{trajectory id: {feature: value}} of the recordings (truth at 1 Hz, per-trajectory latency)."""
    lat = {p["trajectory"]: p["latency_s"]["value"] for p in cal["per_trajectory"]}
    out = {}
    with open_dataset(sea_path) as ds:
        for tid in ds.trajectories():
            tr = ds.load(tid, groups=("truth",))["truth"]
            r = np.gradient(np.unwrap(tr["euler_rad"][:, 2]), tr["time_s"])
            out[tid] = {
                "yaw_rate_p90_degps": float(np.degrees(np.percentile(np.abs(r), 90))),
                "depth_mean_m": float(tr["pos_ned_m"][:, 2].mean()),
                "vdot_z_std_mps2": float(tr["vdot_b_mps2"][:, 2].std()),
                "dvl_lead_s": float(-lat[tid]),
            }
    return out


def in_regime(f: dict, name: str) -> bool:
    """Whether one trajectory's features {feature: value} meet the rule of REGIMES[name]."""
    key, op, thr, _ = REGIMES[name]
    return f[key] > thr if op == ">" else f[key] < thr


def regimes(feats: dict) -> dict:
    """{regime: [trajectory numbers]} by the rules of REGIMES."""
    return {
        name: sorted(int(tid.removeprefix("snapir")) for tid, f in feats.items() if in_regime(f, name))
        for name in REGIMES
    }


def _spec(nums) -> str:
    return ",".join(str(k) for k in nums)


def synthetic_for_fold(
    sea_path,
    train: list[int],
    out: Path,
    seed: int,
    refit_vehicle: bool,
    trajectories: int = TRAJECTORIES,
    fit_trajectories: int = FIT_TRAJECTORIES,
    preset: str = "snapir_calibrated",
) -> tuple[Path, dict]:
    """A synthetic set made from the fold's training trajectories only (module doc), and its aligned
    copy. Another preset than snapir_calibrated (snapir_wide: coverage beyond 1-10) keeps its own
    DVL latency range where it is wider than the calibrated one; the rest of [dvl] is the fold's."""
    spec = _spec(train)
    calibrate(sea_path, out / "cal", spec, seed, randomise=True, command=f"regime fold, trajectories {spec}")
    cfg = load_preset(preset)
    own = list(cfg["dvl"].get("latency_s", [0.0, 0.0]))
    cfg["dvl"].update(tomlio.loads((out / "cal" / "dvl.toml").read_text())["dvl"])
    lat = cfg["dvl"]["latency_s"]
    if preset != "snapir_calibrated" and own[0] <= lat[0] and own[1] >= lat[1]:
        cfg["dvl"]["latency_s"] = own
    cfg["dataset"].update(trajectories=trajectories, duration_s=400.0, seed=seed)
    made = {"dvl_from": spec, "preset": preset, "latency_s": cfg["dvl"]["latency_s"]}
    if refit_vehicle:
        t0 = time.perf_counter()
        grid = dict(zip(kinematics.GRID, [(1.5, 2.0), (0.9, 1.0), (5.0, 10.0), (0.5, 1.0)]))
        rudder0 = [float(x) for x in RUDDER0]
        # the fit's "only measured" trajectories are its training ones too: the test regime is not read
        params = kinematics.fit(sea_path, spec, spec, base_rudder=rudder0, trajectories=fit_trajectories, grid=grid)[
            "best"
        ]["params"]
        xml = out / "snapir_fold.xml"
        xml.write_text(kinematics.candidate_xml(resolve_vehicle_path("snapir_a18d").read_text(), params, rudder0))
        cfg["dataset"]["vehicle"] = str(xml)
        made |= {"vehicle_fit": params, "vehicle_fit_s": round(time.perf_counter() - t0, 1)}
    validate_config(cfg)
    syn = out / "synthetic.h5"
    syn.with_name(syn.name + ".partial").unlink(missing_ok=True)  # a fold starts over as a whole
    generate(cfg, syn, workers=2, overwrite=True, progress=False)
    align_dataset(syn, out / "synthetic_aligned.h5", known_latency=True, overwrite=True)
    return syn, made


def _reusable(fold: Path, train: list[int], seed: int) -> dict | None:
    """The earlier result of a fold whose synthetic sets can be reused by --rerun-recipe (same
    training trajectories and seed, both files present), else None."""
    try:
        old = json.loads((fold / "result.json").read_text())
    except (OSError, ValueError):
        return None
    same = old.get("train") == train and old.get("seed") == seed
    files = (fold / "synthetic.h5").is_file() and (fold / "synthetic_aligned.h5").is_file()
    return old if same and files else None


def run(args) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="auvsim-sea-") as tmp:
        tmp = Path(tmp)
        whole = tmp / "snapir.h5"
        import_snapir(args.sea, whole, train="1-10", test="")
        cal = calibrate(whole, out / "sea_calibration", command="regime folds: every trajectory on its own")
        feats = features(whole, cal)
        regs = regimes(feats)
        (out / "regimes.json").write_text(jsonio.dumps({"features": feats, "regimes": regs}, indent=2))
        LOG.info(f"regimes: {regs}")
        for seed in args.seeds:
            for name in args.folds or list(regs):
                test = regs[name]
                train = [k for k in SEA if k not in test]
                fold = out / f"s{seed}" / name.replace(" ", "_")
                old = _reusable(fold, train, seed) if args.rerun_recipe else None
                if (fold / "result.json").exists() and old is None:
                    continue
                fold.mkdir(parents=True, exist_ok=True)
                t0 = time.perf_counter()
                LOG.info(f"seed {seed}, fold {name!r}: test {test}, train {train}")
                sea = {"as recorded": tmp / f"{fold.name}.h5", "aligned": tmp / f"{fold.name}_aligned.h5"}
                import_snapir(args.sea, sea["as recorded"], train=_spec(train), test=_spec(test), overwrite=True)
                align_dataset(sea["as recorded"], sea["aligned"], cal, overwrite=True)
                if old is not None:  # the fold's synthetic sets as its earlier run made them
                    syn, made = fold / "synthetic.h5", old["synthetic"] | {"reused_from_earlier_run": True}
                else:
                    syn, made = synthetic_for_fold(
                        sea["as recorded"],
                        train,
                        fold,
                        seed,
                        args.refit_vehicle,
                        args.trajectories,
                        FIT_TRAJECTORIES,
                        args.preset,
                    )
                done = run_protocols(
                    {
                        "as recorded": (syn, sea["as recorded"]),
                        "aligned": (fold / "synthetic_aligned.h5", sea["aligned"]),
                    },
                    {p: fold / p.replace(" ", "_") for p in PROTOCOLS},
                    label="vdot_b",
                    label_source="central_difference",
                    seed=seed,
                    epochs=args.epochs,
                    sea_title=f"regime {name!r} (Snapir {_spec(test)})",
                )
                result = {
                    # the wall time of the run that made its synthetic sets (an earlier rerun's keeps it);
                    # sets_wall_known false where a rerun before this fix kept only the rerun's time
                    **(
                        {
                            "earlier_wall_s": old.get("earlier_wall_s", old["wall_s"]),
                            "sets_wall_known": old.get("sets_wall_known", True),
                        }
                        if old
                        else {}
                    ),
                    "regime": name,
                    "seed": seed,
                    "test": test,
                    "train": train,
                    "synthetic": made,
                    "wall_s": round(time.perf_counter() - t0, 1),
                    "protocols": {p: d["report"] for p, d in done.items()},
                }
                (fold / "result.json").write_text(jsonio.dumps(result, indent=2))
                for d in done.values():
                    for title, text in d["tables"]:
                        print(f"--- seed {seed}, {title}\n{text}\n", flush=True)
    return 0


def report(args) -> int:
    out = Path(args.out)
    meta = json.loads((out / "regimes.json").read_text())
    results = [json.loads(p.read_text()) for p in sorted(out.glob("s*/*/result.json"))]
    if not results:
        print(f"regime_folds: error: no fold results under {out}", file=sys.stderr)
        return 2
    seeds = sorted({r["seed"] for r in results})
    presets = sorted({r["synthetic"].get("preset", "snapir_calibrated") for r in results})
    flag = "".join(f" --preset {p}" for p in presets if p != "snapir_calibrated")
    lines = [
        "# Leave-one-regime-out folds on Snapir 1-10 (vdot_b RMSE, m/s², mean ± std over seeds)",
        "",
        f"Made by `python -m experiments.regime_folds run --out {args.out} --seeds {' '.join(map(str, seeds))}{flag}` "
        "and "
        f"`python -m experiments.regime_folds report --out {args.out} --write {args.write}`"
        + (
            f" (training and scoring rerun on the folds' earlier synthetic sets: `run --out {args.out} --seeds "
            f"{' '.join(map(str, seeds))} --rerun-recipe`)."
            if any("earlier_wall_s" in r for r in results)
            else "."
        ),
        "",
        "Each fold tests on one regime's trajectories and trains on all the others (experiments/regime_folds.py: the "
        "synthetic set rebuilt from the fold's training trajectories only). *As recorded*: the files as they are; "
        "*aligned*: each trajectory's DVL moved by its own calibrated latency (one number per 400 s trajectory, "
        "the test trajectories' included). The oracle window is chosen on the test trajectories themselves.",
        "",
        f"Limits: the rules' thresholds were set after looking at these features of 1-10 (no model had been "
        f"scored); the per-fold vehicle fit simulates {FIT_TRAJECTORIES} trajectories per candidate (the full fit "
        "20); a trajectory can belong to several regimes, so folds overlap.",
        "",
        "| regime | rule | trajectories |",
        "| --- | --- | --- |",
    ]
    for name, (_, _, _, text) in REGIMES.items():
        lines.append(f"| {name} | {text} | {', '.join(map(str, meta['regimes'][name]))} |")
    lines += ["", "| trajectory | " + " | ".join(next(iter(meta["features"].values()))) + " |"]
    lines.append("| --- |" + " --- |" * len(next(iter(meta["features"].values()))))
    for tid, f in meta["features"].items():
        lines.append(f"| {tid} | " + " | ".join(f"{v:.3g}" for v in f.values()) + " |")
    lines += summary(results)
    for name in REGIMES:
        rs = [r for r in results if r["regime"] == name]
        if not rs:
            continue
        lines += ["", f"## {name} (test {', '.join(map(str, rs[0]['test']))}; n = {len(rs)} seeds)", ""]
        lines += ["| estimator | as recorded | aligned |", "| --- | --- | --- |"]
        for label, key in ROWS:
            cells = []
            for protocol in PROTOCOLS:
                v = [
                    res["rmse"]
                    for r in rs
                    for k, res in r["protocols"][protocol]["sea_test"].items()
                    if row_key(k) == key
                ]
                cells.append(f"{np.mean(v):.4f} ± {np.std(v):.4f}" if v else "-")
            lines.append(f"| {label} | {cells[0]} | {cells[1]} |")
        windows = {p: sorted({r["protocols"][p]["sea_ls_window"] for r in rs}) for p in ("as recorded", "aligned")}
        oracle = {
            p: sorted({r["protocols"][p]["sea_ls_oracle_window"] for r in rs}) for p in ("as recorded", "aligned")
        }
        lines.append(
            f"| least-squares window: chosen / oracle | {windows['as recorded']} / {oracle['as recorded']} "
            f"| {windows['aligned']} / {oracle['aligned']} |"
        )
        reused = any("earlier_wall_s" in r for r in rs)
        walls = [r.get("earlier_wall_s", r["wall_s"]) for r in rs]
        known = all(r.get("sets_wall_known", True) for r in rs)
        lines.append(
            "| fold wall time [s] (synthetic sets made and both protocols) | "
            + (f"{np.mean(walls):.0f} | |" if known else "not kept (a second rerun overwrote it) | |")
        )
        if reused:
            lines.append(
                f"| training and scoring again (--rerun-recipe) [s] | "
                f"{np.mean([r['wall_s'] for r in rs if 'earlier_wall_s' in r]):.0f} | |"
            )
    text = "\n".join(lines) + "\n"
    if args.write:
        Path(args.write).write_text(text)
    print(text)
    return 0


#: the fine-tuned models and their sea-only counterparts (result names)
FINE_TUNED = ("pretrained + fine-tuned", "linear filter, fine-tuned", "hybrid, fine-tuned")
SEA_ONLY = ("sea-only", "linear filter, sea only")


def _mean_rmse(rs, protocol: str, name: str) -> float:
    v = [r["protocols"][protocol]["sea_test"][name]["rmse"] for r in rs if name in r["protocols"][protocol]["sea_test"]]
    return float(np.mean(v)) if v else float("nan")


def summary(results) -> list[str]:
    """Per fold and protocol, seed means: the best fine-tuned model against least squares (window
    chosen on the fold's training data), zero and each sea-only model, and what pre-training buys
    each model (its fine-tuned RMSE over its sea-only one)."""
    lines = [
        "",
        "## Summary (means over seeds)",
        "",
        "Best fine-tuned: the lowest of the fine-tuned CNN-LSTM, linear filter and hybrid. Ratios below 1: "
        "the fine-tuned model ahead. Pre-training gain: a model's sea-only RMSE over its fine-tuned one, minus 1.",
        "",
        "| regime | protocol | best fine-tuned | / least squares | / zero | / sea-only CNN-LSTM | / sea-only linear "
        "filter | pre-training gain, CNN-LSTM | pre-training gain, linear filter |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name in REGIMES:
        rs = [r for r in results if r["regime"] == name]
        if not rs:
            continue
        for protocol in PROTOCOLS:
            ft = {k: _mean_rmse(rs, protocol, k) for k in FINE_TUNED}
            best = min(ft, key=lambda k: ft[k] if np.isfinite(ft[k]) else np.inf)
            res = rs[0]["protocols"][protocol]["sea_test"]
            ls = _mean_rmse(rs, protocol, next(k for k in res if k.startswith("least squares")))
            zero = _mean_rmse(rs, protocol, "zero")
            cnn, lin = (_mean_rmse(rs, protocol, k) for k in SEA_ONLY)
            b = ft[best]
            lines.append(
                f"| {name} | {protocol} | {best} {b:.4f} | {b / ls:.2f} | {b / zero:.2f} | {b / cnn:.2f} | {b / lin:.2f} "
                f"| {cnn / ft['pretrained + fine-tuned'] - 1:+.0%} | {lin / ft['linear filter, fine-tuned'] - 1:+.0%} |"
            )
    return lines


def main(argv=None) -> int:
    ap = console.parser(prog="python -m experiments.regime_folds", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("run", help="train and score every regime fold")
    p.add_argument("--out", required=True, help="output folder (folds already done there are kept)")
    p.add_argument("--sea", default=str(DEFAULT_SEA), help="Snapir A-KIT folder")
    p.add_argument("--seeds", type=int, nargs="+", default=[0], help="dataset and training seeds")
    p.add_argument("--folds", nargs="*", help=f"regimes to run (default all: {', '.join(REGIMES)})")
    p.add_argument("--epochs", type=int, default=30, help="training epochs (the paper's 30)")
    p.add_argument("--trajectories", type=int, default=TRAJECTORIES, help="synthetic 400 s trajectories per fold")
    p.add_argument(
        "--no-refit-vehicle",
        dest="refit_vehicle",
        action="store_false",
        help="keep the Snapir vehicle fitted on 1-7 instead of refitting it on each fold's training trajectories",
    )
    p.add_argument(
        "--preset",
        default="snapir_calibrated",
        help="the synthetic sets' preset (snapir_wide: depths, waves and DVL leads beyond 1-10; docs/coverage.md)",
    )
    p.add_argument(
        "--rerun-recipe",
        action="store_true",
        help="for folds already run: keep their synthetic sets and vehicle fit, rerun training and scoring",
    )
    p = sub.add_parser("report", help="the markdown table of the folds run")
    p.add_argument("--out", required=True, help="the run's output folder")
    p.add_argument("--write", help="markdown file to write (e.g. docs/regime_folds.md)")
    args = ap.parse_args(argv)
    try:
        return run(args) if args.cmd == "run" else report(args)
    except (ValueError, FileNotFoundError, OSError) as exc:
        return console.error("regime_folds", exc)


if __name__ == "__main__":
    sys.exit(main())
