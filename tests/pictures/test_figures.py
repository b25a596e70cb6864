"""Trajectory figures: the plotted arrays are the data, and footprints lie on the seabed."""

from __future__ import annotations

import json

import numpy as np
import pytest

from auvsim.cli import main as auvsim
from auvsim.data import generate as datagen
from auvsim.data.config import load_preset
from auvsim.data.reader import open_dataset
from auvsim.environment.seabed import seabed_of_dataset
from auvsim.pictures.figures import beam_footprint_map, dvl_timeline, footprints, track_3d
from auvsim.sensors.dvl import beam_geometry


@pytest.fixture(scope="module")
def traj(tmp_path_factory):
    cfg = load_preset("stress")
    cfg["dataset"].update({"trajectories": 1, "duration_s": 60.0, "batch_size": 1})
    cfg["dvl"]["outages"] = [{"start_s": 20.0, "end_s": 30.0, "beams": "all"}]
    p = tmp_path_factory.mktemp("fig") / "t.h5"
    datagen.generate(cfg, p, progress=False)
    with open_dataset(p) as ds:
        arr = ds.load("000000", groups=("truth", "dvl"))
        return p, ds.settings, seabed_of_dataset(ds), arr["truth"], arr["dvl"]


def test_footprints_lie_on_the_seabed(traj):
    _, cfg, sb, tr, dv = traj
    pts, valid = footprints(tr, dv, *beam_geometry(cfg.dvl.config))
    assert valid.sum() > 20
    p = pts[valid]
    # the stored slant ranges end on the seabed model (stamps coincide with truth samples)
    assert np.abs(p[:, 2] - sb.seabed_depth(p[:, 0], p[:, 1])).max() < 1e-3
    assert np.isnan(pts[~valid]).all()


def test_plotted_arrays_are_the_data(traj):
    _, cfg, sb, tr, dv = traj
    fig = track_3d(tr, sb)
    x, y, z = fig.axes[0].lines[0].get_data_3d()
    step = int(round(1.0 / np.median(np.diff(tr["time_s"]))))
    assert np.allclose(x, tr["pos_ned_m"][::step, 1]) and np.allclose(y, tr["pos_ned_m"][::step, 0])
    assert np.allclose(z, tr["pos_ned_m"][::step, 2])
    beams_b, lever_b = beam_geometry(cfg.dvl.config)
    fig = beam_footprint_map(tr, dv, beams_b, lever_b, sb)
    ax = fig.axes[0]
    pts, valid = footprints(tr, dv, beams_b, lever_b)
    for i, coll in enumerate(ax.collections[-4:]):
        off = coll.get_offsets()
        assert np.allclose(off[:, 0], pts[valid[:, i], i, 1]) and np.allclose(off[:, 1], pts[valid[:, i], i, 0])
    assert ax.get_xlabel() == "east [m]" and ax.get_ylabel() == "north [m]"
    fig = dvl_timeline(dv, tr)
    img = fig.axes[0].images[0].get_array()
    assert np.array_equal(np.asarray(img), dv["beam_valid"].astype(float).T)
    t, lock = fig.axes[1].lines[0].get_data()
    assert np.array_equal(t, dv["time_s"]) and np.array_equal(lock, dv["bottom_lock"].astype(float))
    assert fig.axes[2].get_ylabel() == "altitude [m]" and fig.axes[2].get_xlabel() == "t [s]"


def test_cli_writes_three_figures(traj, tmp_path):
    p = traj[0]
    assert auvsim(["figures", "--data", str(p), "--trajectory", "000000", "--out", str(tmp_path)]) == 0
    for name in ("track3d", "footprints", "dvl_timeline"):
        f = tmp_path / f"{name}.png"
        assert f.stat().st_size > 10_000, name


def test_error_tails_plot_the_sorted_absolute_errors():
    from types import SimpleNamespace

    from auvsim.training.evaluate import error_tails

    rng = np.random.default_rng(0)
    y = rng.normal(size=(200, 3))
    a = y + rng.normal(scale=0.1, size=(200, 3))
    ok = np.ones(200, bool)
    ok[:10] = False
    fig = error_tails(SimpleNamespace(y=y), {"est": (a, ok)}, "vdot_b")
    for i in range(3):
        x, frac = fig.axes[i].lines[0].get_data()
        e = np.sort(np.abs(a[ok, i] - y[ok, i]))
        assert np.allclose(x, np.maximum(e, 1e-6)) and np.allclose(frac, 1 - np.arange(190) / 190)
        assert "estimate − label" in fig.axes[i].get_xlabel() and "m/s²" in fig.axes[i].get_xlabel()
    assert fig.axes[0].get_ylabel()


def test_availability_figure_bars_are_the_means(tmp_path):
    from auvsim.stress.report import availability_by_condition, availability_figure

    rows = [
        {"condition": c, "estimator": e, "availability": v, "maneuver": m}
        for c, e, m, v in [
            ("nominal", "ls4", "a", 1.0),
            ("nominal", "ls4", "b", 0.8),
            ("outage_30", "ls4", "a", 0.5),
            ("nominal", "cnn", "a", 0.9),
            ("outage_30", "cnn", "a", 0.7),
            ("outage_30", "cnn", "b", float("nan")),
        ]
    ]
    conds, ests, A = availability_by_condition(rows)
    assert conds == ["nominal", "outage_30"] and ests == ["ls4", "cnn"]
    assert np.allclose(A, [[0.9, 0.9], [0.5, 0.7]])
    fig = availability_figure(rows, tmp_path / "a.png")
    heights = [[p.get_height() for p in c] for c in fig.axes[0].containers]
    assert np.allclose(np.array(heights).T, A)
    assert (tmp_path / "a.png").stat().st_size > 5000


def test_prediction_figure_has_a_column_per_test_trajectory():
    from types import SimpleNamespace

    from auvsim.training.evaluate import prediction_figure

    tid = np.array(["a"] * 5 + ["b"] * 5, dtype=object)
    t = np.tile(np.arange(5.0), 2)[:, None] * np.ones((1, 3))
    y = np.arange(30.0).reshape(10, 3)
    a = y + 1.0
    ok = np.ones(10, bool)
    ok[7] = False
    fig = prediction_figure(SimpleNamespace(tid=tid, t=t, y=y), {"zero": (0 * y, ok), "m": (a, ok)}, "vdot_b")
    axes = np.array(fig.axes).reshape(3, 2)
    for c, name in enumerate(("a", "b")):
        sel = tid == name
        for i in range(3):
            truth, est = axes[i, c].lines[0].get_ydata(), axes[i, c].lines[1].get_ydata()
            assert np.array_equal(truth, y[sel, i])
            assert np.array_equal(est, np.where(ok[sel], a[sel, i], np.nan), equal_nan=True)
            assert len(axes[i, c].lines) == 2  # the zero predictor is not drawn
        assert name in axes[0, c].get_title() and "vdot_b" in axes[0, c].get_title()
    assert "m/s²" in axes[0, 0].get_ylabel()


def test_the_footprint_map_draws_the_missions_waypoints(tmp_path):
    """A waypoint mission's points (relative to the start) are drawn where they lie: origin + points."""
    from auvsim.guidance.maneuvers import validate_mission
    from auvsim.pictures.figures import _waypoints_of

    mission = {
        "start": {"speed_mps": 1.5, "depth_m": 10.0},
        "segments": [{"type": "waypoints", "points": [[40.0, 0.0], [40.0, 30.0]], "duration_s": 60.0}],
    }
    cfg = load_preset("quick")
    cfg["dataset"].update({"trajectories": 1, "duration_s": 60.0, "batch_size": 1})
    cfg["mission"]["missions"] = [validate_mission(mission)]
    p = tmp_path / "w.h5"
    datagen.generate(cfg, p, progress=False)
    with open_dataset(p) as ds:
        attrs = dict(ds.file["trajectories/000000"].attrs)
        arr = ds.load("000000", groups=("truth", "dvl"))
        settings, sb = ds.settings, seabed_of_dataset(ds)
    w = _waypoints_of(attrs)
    np.testing.assert_allclose(w, np.array([[40.0, 0.0], [40.0, 30.0]]) + attrs["origin_ne_m"])
    fig = beam_footprint_map(arr["truth"], arr["dvl"], *beam_geometry(settings.dvl.config), sb, waypoints_ne=w)
    (line,) = [ln for ln in fig.axes[0].lines if ln.get_label().startswith("waypoints")]
    np.testing.assert_allclose(np.column_stack(line.get_data()), w[:, ::-1])  # east on x, north on y
    assert _waypoints_of({"mission": json.dumps({"segments": [{"type": "straight"}]}), "origin_ne_m": [0, 0]}) is None
