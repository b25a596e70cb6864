"""Command line of generate.py (kept in the package so that it is importable and tested)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from auvsim import console
from auvsim.data.config import (
    ConfigError,
    DatasetConfig,
    apply_override,
    build_config,
    load_preset,
    load_toml,
    preset_names,
    seabed_warnings,
)
from auvsim.data.generate import WRITERS, generate
from auvsim.data.plan import planned_bytes
from auvsim.guidance.maneuvers import MissionError, load_missions, mission_duration
from auvsim.guidance.missions import examples, mission_path
from auvsim.guidance.waypoint_check import closest_approaches, leg_warnings, waypoint_segments

LOG = console.logger("generate")


def config_from_args(args) -> DatasetConfig:
    """The run's configuration from the command line (preset or file, mission, options, --set),
    checked once and typed."""
    if args.config:
        cfg = load_toml(args.config)
    else:
        cfg = load_preset(args.preset)
    ds = cfg.setdefault("dataset", {})
    if args.mission:
        try:
            missions = load_missions(mission_path(args.mission))
        except (MissionError, FileNotFoundError) as exc:
            raise ConfigError(str(exc)) from None
        cfg.setdefault("mission", {})["missions"] = missions
        if args.duration is None:  # the longest mission; a shorter one holds its last segment to the end
            ds["duration_s"] = max(mission_duration(m) for m in missions)
    for key, val in (
        ("trajectories", args.trajectories),
        ("duration_s", args.duration),
        ("seed", args.seed),
        ("vehicle", args.vehicle),
    ):
        if val is not None:
            ds[key] = val
    for s in args.set or []:
        apply_override(cfg, s)
    return build_config(cfg)


def main(argv=None) -> int:
    ap = console.parser(prog="auvsim generate", description="Generate an auvsim HDF5 dataset.")
    src = ap.add_mutually_exclusive_group()
    src.add_argument("--preset", default="quick", help=f"preset name: {', '.join(preset_names())}")
    src.add_argument("--config", help="a full configuration in TOML")
    ap.add_argument("--out", required=True, help="output .h5 file")
    ap.add_argument("--trajectories", type=int, help="number of trajectories (default: the preset's)")
    ap.add_argument("--duration", type=float, help="seconds per trajectory")
    ap.add_argument("--seed", type=int)
    ap.add_argument("--vehicle", help="a shipped vehicle's name or the path of a vehicle file")
    ap.add_argument(
        "--mission",
        help="a mission file (TOML: one mission, or [[missions]] flown in turn by the "
        f"trajectories), or a shipped example ({', '.join(examples())}), instead of random missions; "
        "--duration defaults to the longest",
    )
    ap.add_argument("--workers", type=int, default=1, help="local worker processes")
    ap.add_argument(
        "--writer",
        choices=("auto", *WRITERS),
        default="auto",
        help="one worker: write each batch in line, or while the next is simulated in a forked child or a "
        "thread; auto: for several batches on several CPUs the forked child where this process may fork "
        "(Linux), else the thread; in line otherwise (docs/benchmarks.md)",
    )
    ap.add_argument("--scheduler", help="address of a Dask distributed scheduler")
    ap.add_argument("--set", action="append", metavar="KEY=VALUE", help="override, e.g. dvl.loss_probability=0.1")
    ap.add_argument("--resume", action="store_true", help="continue an interrupted run, keeping finished trajectories")
    ap.add_argument("--overwrite", action="store_true", help="replace an existing output file")
    args = ap.parse_args(argv)
    try:
        cfg = config_from_args(args)
        for w in seabed_warnings(cfg):
            LOG.warning(f"warning: {w}")
        ds = cfg.dataset
        LOG.info(
            f"{ds.trajectories} trajectories x {ds.duration_s:g} s of {ds.vehicle}, "
            f"about {planned_bytes(cfg) / 1e6:,.0f} MB"
        )
        check_waypoints(cfg)
        summary = generate(
            cfg,
            args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            resume=args.resume,
            overwrite=args.overwrite,
            progress=not args.quiet,
            writer=None if args.writer == "auto" else args.writer,
        )
    except ConfigError as exc:
        return console.error("auvsim generate", exc)
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM (console.Terminated)
        what, code = console.stopped(exc)
        partial = Path(args.out).with_name(Path(args.out).name + ".partial")
        kept = f"; finished trajectories are kept in {partial} (rerun with --resume)" if partial.exists() else ""
        print(f"auvsim generate: {what}{kept}", file=sys.stderr)
        return code
    if any(waypoint_segments(m) for m in cfg.mission.missions):
        summary["waypoints"] = waypoint_report(cfg, Path(args.out))
    print(json.dumps(summary, indent=2))
    return 0


def check_waypoints(cfg: DatasetConfig) -> None:
    """Warn, before the run, about waypoint legs and turns tighter than the vehicle's turning circle."""
    if not any(waypoint_segments(m) for m in cfg.mission.missions):
        return
    from auvsim.dynamics.validate import turning_diameter

    d_t = turning_diameter(cfg.dataset.vehicle)
    LOG.info(
        f"{cfg.dataset.vehicle}: turning diameter {d_t:.1f} m at full rudder (the waypoint legs are checked against it)"
    )
    for j, m in enumerate(cfg.mission.missions):
        for w in leg_warnings(m, d_t, m.get("name", f"mission {j}")):
            LOG.warning(f"warning: {w}")


def waypoint_report(cfg: DatasetConfig, out: Path) -> dict:
    """Per mission with waypoints, the closest approach to each of them by the first trajectory flying it
    (trajectory j flies missions[j % len]); points missed by more than their radius_m are warned about."""
    from auvsim.data.reader import open_dataset

    missions, report = cfg.mission.missions, {}
    with open_dataset(out) as ds:
        for j, m in enumerate(missions[: cfg.dataset.trajectories]):
            if not waypoint_segments(m):
                continue
            tid = f"{j:06d}"
            tr = ds.load(tid, groups=("truth",))["truth"]
            rows = closest_approaches(
                m, tr["pos_ned_m"], tr["time_s"], ds.file[f"trajectories/{tid}"].attrs["origin_ne_m"]
            )
            name = m.get("name", f"mission {j}")
            for r in rows:
                say = LOG.info if r["reached"] else LOG.warning
                say(
                    f"{'' if r['reached'] else 'warning: '}{name} (trajectory {tid}) segment {r['segment']} point "
                    f"{r['point']}: closest approach {r['closest_m']:.1f} m (radius {r['radius_m']:g} m)"
                )
            report[name] = {"trajectory": tid, "points": rows}
    return report
