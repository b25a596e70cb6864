"""Figures of one generated trajectory: 3-D track over the seabed, beam footprints, DVL validity timeline.

    auvsim figures --data data/quick.h5 --trajectory 000000 --out out/fig
        -> track3d.png, footprints.png, dvl_timeline.png

Each function returns the matplotlib Figure (tests read the plotted arrays back
from it). Frames and units: positions NED in m (plotted as north, east and depth
positive down), time in s from the start of the trajectory, ranges in m.
Footprints are where each valid beam met the seabed at the ping's measurement
time: p_NED + C_nb (lever arm + slant range · beam unit vector), body FRD.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from auvsim import console, frames
from auvsim.data.reader import DatasetError, open_dataset
from auvsim.environment.seabed import seabed_of_dataset


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def footprints(truth: dict, dvl: dict, beams_b: np.ndarray, lever_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Seabed points [J, 4, 3] (NED, m) of each beam at each ping, NaN where the beam was invalid,
    and the validity [J, 4]; pose taken at the truth sample nearest to the ping's measured_at_s."""
    t = truth["time_s"]
    k = np.clip(np.searchsorted(t, dvl["measured_at_s"]), 0, len(t) - 1)
    k = np.where((k > 0) & (np.abs(t[k - 1] - dvl["measured_at_s"]) < np.abs(t[k] - dvl["measured_at_s"])), k - 1, k)
    C = frames.quat_to_rotmat(truth["q_nb"][k])  # [J, 3, 3]
    origin = truth["pos_ned_m"][k] + np.einsum("jab,b->ja", C, lever_b)
    dirs = np.einsum("jab,ib->jia", C, beams_b)  # [J, 4, 3]
    valid = dvl["beam_valid"].astype(bool) & np.isfinite(dvl["beam_range_m"])
    rng = np.where(valid, dvl["beam_range_m"], np.nan)
    return origin[:, None, :] + dirs * rng[..., None], valid


def _seabed_grid(seabed, north, east, margin=60.0, n=120):
    n0, n1 = np.nanmin(north) - margin, np.nanmax(north) + margin
    e0, e1 = np.nanmin(east) - margin, np.nanmax(east) + margin
    N, E = np.meshgrid(np.linspace(n0, n1, n), np.linspace(e0, e1, n), indexing="ij")
    return N, E, seabed.seabed_depth(N.ravel(), E.ravel()).reshape(N.shape)


def track_3d(truth: dict, seabed, title: str = ""):
    """The track (every 1 s) in 3-D over the seabed surface around it."""
    plt = _plt()
    step = max(1, int(round(1.0 / max(np.median(np.diff(truth["time_s"])), 1e-9))))
    p = truth["pos_ned_m"][::step]
    fig = plt.figure(figsize=(8, 6))
    ax = fig.add_subplot(projection="3d")
    if seabed is not None:
        N, E, D = _seabed_grid(seabed, p[:, 0], p[:, 1], n=60)
        ax.plot_surface(E, N, D, cmap="copper_r", alpha=0.6, linewidth=0, antialiased=False)
    ax.plot(p[:, 1], p[:, 0], p[:, 2], color="C0", lw=2, label="track (1 s steps)")
    ax.scatter(p[:1, 1], p[:1, 0], p[:1, 2], color="C2", s=40, label="start")
    ax.set(xlabel="east [m]", ylabel="north [m]", zlabel="depth [m] (NED down)", title=title or "track over the seabed")
    ax.invert_zaxis()
    ax.legend(loc="upper left", fontsize=8)
    return fig


def beam_footprint_map(truth: dict, dvl: dict, beams_b, lever_b, seabed, title: str = "", waypoints_ne=None):
    """Plan view: seabed depth, the track, the valid beams' seabed points per beam, and the mission's
    waypoints and legs (waypoints_ne [K, 2] NED north/east [m], absolute) where it has them."""
    plt = _plt()
    pts, valid = footprints(truth, dvl, beams_b, lever_b)
    p = truth["pos_ned_m"]
    fig, ax = plt.subplots(figsize=(8, 7))
    if seabed is not None:
        N, E, D = _seabed_grid(seabed, p[:, 0], p[:, 1])
        cs = ax.contourf(E, N, D, levels=20, cmap="copper_r")
        fig.colorbar(cs, ax=ax, label="seabed depth [m] (NED down)")
    ax.plot(p[:, 1], p[:, 0], "w-", lw=1.5, label="track")
    if waypoints_ne is not None and len(waypoints_ne):
        w = np.asarray(waypoints_ne, float)
        ax.plot(w[:, 1], w[:, 0], "c--", lw=1, marker="D", ms=6, mfc="none", label=f"waypoints ({len(w)}) and legs")
    for i in range(pts.shape[1]):
        ok = valid[:, i]
        ax.scatter(pts[ok, i, 1], pts[ok, i, 0], s=6, color=f"C{i}", label=f"beam {i + 1} ({int(ok.sum())} valid)")
    lost = int((~valid).sum())
    ax.set(
        xlabel="east [m]",
        ylabel="north [m]",
        aspect="equal",
        title=title or f"beam footprints on the seabed\n({lost} invalid beam-pings not drawn)",
    )
    ax.legend(fontsize=8, loc="best", markerscale=2)
    return fig


def dvl_timeline(dvl: dict, truth: dict | None = None, title: str = ""):
    """Per-beam validity, bottom lock and altitude against time."""
    plt = _plt()
    t = dvl["time_s"]
    fig, ax = plt.subplots(3, 1, figsize=(10, 6), sharex=True, gridspec_kw={"height_ratios": [2, 1, 2]})
    V = dvl["beam_valid"].astype(float).T
    nb = V.shape[0]
    ax[0].imshow(
        V, aspect="auto", cmap="RdYlGn", vmin=0, vmax=1, interpolation="nearest", extent=(t[0], t[-1], nb + 0.5, 0.5)
    )
    ax[0].set(ylabel="beam", yticks=range(1, nb + 1), title=title or "DVL validity (green: valid, red: invalid)")
    ax[1].step(t, dvl["bottom_lock"].astype(float), where="post", color="k")
    ax[1].set(ylabel="bottom lock", yticks=[0, 1], ylim=(-0.1, 1.1))
    alt = dvl["altitude_m"] if "altitude_m" in dvl else np.full(len(t), np.nan)
    ax[2].plot(t, alt, color="C0", label="altitude at the ping")
    ax[2].set(ylabel="altitude [m]", xlabel="t [s]")
    ax[2].legend(fontsize=8)
    fig.tight_layout()
    return fig


def _waypoints_of(attrs) -> np.ndarray | None:
    """The absolute waypoints [K, 2] (NED north/east m) of a trajectory's mission, or None."""
    from auvsim.guidance.waypoint_check import waypoint_segments

    try:
        mission = json.loads(attrs["mission"])
        origin = np.asarray(attrs["origin_ne_m"], float)
    except (KeyError, ValueError, TypeError):
        return None
    segs = waypoint_segments(mission) if isinstance(mission, dict) else []
    return np.concatenate([pts + origin for _, pts, _, _ in segs]) if segs else None


def write_figures(data, trajectory: str, out) -> list[str]:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with open_dataset(data) as ds:
        cfg = ds.settings
        seabed = seabed_of_dataset(ds)
        arr = ds.load(trajectory, groups=("truth", "dvl"))
        waypoints = _waypoints_of(ds.file[f"trajectories/{trajectory}"].attrs)
    if "truth" not in arr or "dvl" not in arr:
        raise DatasetError(f"{data}: trajectory {trajectory} needs both truth and dvl groups")
    plt = _plt()
    from auvsim.sensors.dvl import beam_geometry

    beams_b, lever_b = beam_geometry(cfg.dvl.config)
    made = []
    for name, fig in (
        ("track3d", track_3d(arr["truth"], seabed, f"trajectory {trajectory}: track over the seabed")),
        ("footprints", beam_footprint_map(arr["truth"], arr["dvl"], beams_b, lever_b, seabed, waypoints_ne=waypoints)),
        ("dvl_timeline", dvl_timeline(arr["dvl"], arr["truth"], f"trajectory {trajectory}: DVL validity")),
    ):
        fig.savefig(out / f"{name}.png", dpi=90, bbox_inches="tight")
        plt.close(fig)
        made.append(str(out / f"{name}.png"))
    return made


def main(argv=None) -> int:
    ap = console.parser(prog="auvsim figures", description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", required=True)
    ap.add_argument("--trajectory", default="000000")
    ap.add_argument("--out", required=True, help="output folder")
    args = ap.parse_args(argv)
    try:
        print(json.dumps(write_figures(args.data, args.trajectory, args.out)))
    except DatasetError as exc:
        return console.error("auvsim figures", exc)
    return 0


if __name__ == "__main__":
    sys.exit(main())
