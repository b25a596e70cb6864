"""`auvsim render`: beam geometry against the seabed model, frames that are not blank, an MP4 that decodes."""

from __future__ import annotations

import numpy as np
import pytest

from auvsim.cli import main as auvsim
from auvsim.data import generate as datagen
from auvsim.data.config import load_preset
from auvsim.data.reader import open_dataset
from auvsim.environment.seabed import seabed_of_dataset
from auvsim.pictures.render import INVALID_RGBA, VALID_RGBA, MissionRenderer, RenderError, beam_hits


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    cfg = load_preset("quick")
    cfg["dataset"].update({"trajectories": 1, "duration_s": 12.0, "batch_size": 1})
    cfg["seabed"].update({"kind": "rough", "roughness_m": 2.0})
    p = tmp_path_factory.mktemp("render") / "small.h5"
    datagen.generate(cfg, p, progress=False)
    return p


@pytest.fixture(scope="module")
def renderer(small):
    try:
        r = MissionRenderer(small, "000000", width=160, height=96)
    except RenderError as exc:
        pytest.skip(f"no offscreen OpenGL here: {exc}")
    yield r
    r.close()


def test_beam_hits_lie_on_the_seabed_and_match_the_simulated_ranges(small, renderer):
    with open_dataset(small) as ds:
        sb = seabed_of_dataset(ds)
        tr, dv = ds.load("000000")["truth"], ds.load("000000")["dvl"]
    checked = 0
    for j in range(0, len(dv["time_s"]), 3):
        k = int(np.argmin(np.abs(tr["time_s"] - dv["measured_at_s"][j])))
        assert abs(tr["time_s"][k] - dv["measured_at_s"][j]) < 1e-9
        renderer.world.set_state(pos_ned=tr["pos_ned_m"][k], q_nb=tr["q_nb"][k])
        import mujoco

        mujoco.mj_forward(renderer.model, renderer.data)
        hits, rng, _, _ = beam_hits(
            renderer.model,
            renderer.data,
            tr["pos_ned_m"][k],
            tr["q_nb"][k],
            renderer.beams_b,
            renderer.lever_b,
            renderer.max_range,
        )
        ok = np.isfinite(rng)
        assert ok.all()
        # independent of MuJoCo's ray cast: the terrain's own triangle interpolation
        assert np.abs(hits[:, 2] - sb.seabed_depth(hits[:, 0], hits[:, 1])).max() < 1e-3
        valid = dv["beam_valid"][j].astype(bool)
        assert np.allclose(rng[valid], dv["beam_range_m"][j][valid], atol=1e-6)
        checked += 1
    assert checked >= 3


def test_frames_are_not_blank_and_show_the_beams(renderer):
    for t in (0.5, 6.0, 11.0):
        img = renderer.frame(t)
        assert img.shape == (96, 160, 3) and img.dtype == np.uint8
        assert img.std() > 5.0
        r, g, b = (img[..., c].astype(int) for c in range(3))
        green = (g > r + 40) & (g > b + 30)
        assert green.sum() >= 5, t  # the valid beams are drawn in VALID_RGBA
    assert VALID_RGBA != INVALID_RGBA


def _hull_rows(r: MissionRenderer, t: float) -> float:
    """The share of the frame's rows that show the hull: MuJoCo's segmentation render of the scene
    the frame draws (geom ids per pixel)."""
    import mujoco

    r.frame(t)  # places the vehicle and the camera
    r.renderer.enable_segmentation_rendering()
    try:
        r.renderer.update_scene(r.data, camera=r.cam, scene_option=r.opt)
        seg = r.renderer.render()
    finally:
        r.renderer.disable_segmentation_rendering()
    hull = int(r.model.body("v0").geomadr[0])  # the vehicle body's one geom
    rows = ((seg[..., 0] == hull) & (seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM))).any(axis=1)
    return rows.mean()


def test_the_follow_camera_shows_the_hull_large_and_the_frame_has_its_key(small):
    """--camera follow (the default) keeps the hull at >= 10 % of the frame height (twice the 5 % asked
    for; 20 % measured) at every time checked; the overview shows it smaller; every frame carries the
    beam colour key (top right)."""
    try:
        follow = MissionRenderer(small, "000000", width=320, height=180)
        overview = MissionRenderer(small, "000000", width=320, height=180, camera="overview")
    except RenderError as exc:
        pytest.skip(f"no offscreen OpenGL here: {exc}")
    try:
        for t in (1.0, 6.0, 11.0):
            share = _hull_rows(follow, t)
            assert share >= 0.10, (t, share)
            assert _hull_rows(overview, t) < share
        img = follow.frame(6.0)
        key = img[:40, -120:].reshape(-1, 3).astype(int)
        for rgba in (VALID_RGBA, INVALID_RGBA):  # the key's colour squares
            c = np.array([int(255 * v) for v in rgba[:3]])
            assert (np.abs(key - c).max(axis=1) < 12).sum() >= 4, rgba
    finally:
        follow.close()
        overview.close()
    with pytest.raises(RenderError, match="--camera"):
        MissionRenderer(small, "000000", camera="orbit")


def test_cli_writes_an_mp4_that_decodes(small, tmp_path, capsys):
    av = pytest.importorskip("av", reason="PyAV not installed (pip install 'auvsim[render]')")
    out = tmp_path / "m.mp4"
    rc = auvsim(
        [
            "render",
            "--data",
            str(small),
            "--trajectory",
            "0",
            "--duration",
            "2",
            "--fps",
            "10",
            "--size",
            "160x96",
            "--out",
            str(out),
        ]
    )
    if rc == 2 and "OpenGL" in capsys.readouterr().err:
        pytest.skip("no offscreen OpenGL here")
    assert rc == 0
    with av.open(str(out)) as c:
        frames = [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]
    assert len(frames) == 21 and frames[0].shape == (96, 160, 3)
    assert not list(tmp_path.glob("*.partial*"))


@pytest.mark.parametrize(
    "args, message",
    [
        (["--size", "161x96"], "must be even"),
        (["--fps", "0"], "between 1 and 60"),
        (["--out", "m.gif"], "give an .mp4 file name"),
        (["--start", "500"], "outside the trajectory"),
    ],
)
def test_bad_options_are_named(small, tmp_path, capsys, args, message):
    base = ["render", "--data", str(small), "--duration", "1", "--size", "64x48", "--out", str(tmp_path / "m.mp4")]
    rc = auvsim(base + args if "--out" not in args else base[:-2] + args)
    err = capsys.readouterr().err
    if "OpenGL" in err:
        pytest.skip("no offscreen OpenGL here")
    assert rc == 2 and message in err and "Traceback" not in err
