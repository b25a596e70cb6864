"""`auvsim render`: a mission video, MuJoCo offscreen, from a dataset trajectory or a preset.

    MUJOCO_GL=egl auvsim render --preset quick --trajectory 0 --duration 60 --out mission.mp4
    MUJOCO_GL=egl auvsim render --data data/quick.h5 --trajectory 000003 --out t3.mp4
    MUJOCO_GL=egl auvsim render --data data/quick.h5 --start 25 --out still.png   (one frame)

The trajectory is replayed from its stored truth (pose at each frame, nearest
truth sample), not re-simulated, so any generated dataset can be rendered. Each
frame shows the vehicle over the dataset's seabed heightfield (rebuilt by
terrain.seabed_of_dataset), the four DVL beams ray-cast from the vehicle's pose
to the seabed (green: the beam was valid at the latest ping; red: invalid, drawn
to max range or 10 m), the track of the last minutes, and an overlay with time,
depth, altitude, speed and bottom lock. Encoded with PyAV (H.264 in the wheel;
`pip install auvsim[render]`). Offscreen rendering needs an OpenGL backend:
MUJOCO_GL=egl on these machines (osmesa is not installed).
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from auvsim import console, frames
from auvsim.data.reader import DatasetError, open_dataset
from auvsim.environment.seabed import SEABED_GROUP, seabed_of_dataset
from auvsim.sensors.dvl import beam_geometry

VALID_RGBA = (0.1, 0.9, 0.2, 0.9)
INVALID_RGBA = (0.95, 0.15, 0.1, 0.9)
TRACK_RGBA = (1.0, 0.85, 0.1, 0.9)
INVALID_STUB_M = 10.0


class RenderError(ValueError):
    """A render that cannot be made; the message names the cause (no GL, no seabed, bad option)."""


def beam_hits(model, data, pos_ned, q_nb, beams_b, lever_b, max_range_m: float):
    """Seabed hit points [4, 3] (NED, m) of the beams from one pose by MuJoCo ray casts against the
    seabed geom group, and their slant ranges [4] (NaN where no seabed within max_range_m)."""
    import mujoco

    C = frames.quat_to_rotmat(np.asarray(q_nb, float))
    origin = np.asarray(pos_ned, float) + C @ lever_b
    dirs = beams_b @ C.T
    group = np.zeros(6, np.uint8)
    group[SEABED_GROUP] = 1
    gid = np.zeros(1, np.int32)
    rng = np.full(len(dirs), np.nan)
    for i, d in enumerate(dirs):
        r = mujoco.mj_ray(model, data, frames.ned_to_mj(origin), frames.ned_to_mj(d), group, 1, -1, gid)
        if 0 <= r <= max_range_m:
            rng[i] = r
    return origin + dirs * np.nan_to_num(rng, nan=0.0)[:, None], rng, origin, dirs


def _connector(scene, a_ned, b_ned, width, rgba):
    import mujoco

    if scene.ngeom >= scene.maxgeom:
        return
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(
        g, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3), np.zeros(9), np.asarray(rgba, np.float32)
    )
    mujoco.mjv_connector(
        g,
        mujoco.mjtGeom.mjGEOM_CAPSULE,
        width,
        frames.ned_to_mj(np.asarray(a_ned, float)),
        frames.ned_to_mj(np.asarray(b_ned, float)),
    )
    scene.ngeom += 1


def _sphere(scene, p_ned, radius, rgba):
    import mujoco

    if scene.ngeom >= scene.maxgeom:
        return
    mujoco.mjv_initGeom(
        scene.geoms[scene.ngeom],
        mujoco.mjtGeom.mjGEOM_SPHERE,
        np.full(3, radius),
        frames.ned_to_mj(np.asarray(p_ned, float)),
        np.eye(3).ravel(),
        np.asarray(rgba, np.float32),
    )
    scene.ngeom += 1


def _overlay(img: np.ndarray, lines: list[str], key=(), scale: str = "") -> np.ndarray:
    """The state box (top left), the colour key (top right: (rgba 0-1, label)) and a scale line (bottom)."""
    from PIL import Image, ImageDraw, ImageFont

    im = Image.fromarray(img)
    draw = ImageDraw.Draw(im, "RGBA")
    size = max(10, img.shape[0] // 32)
    font = ImageFont.load_default(size=size)
    pad = size // 2
    w = max(draw.textlength(s, font=font) for s in lines) + 2 * pad
    h = len(lines) * (size + 4) + 2 * pad
    draw.rectangle([8, 8, 8 + w, 8 + h], fill=(0, 0, 0, 150))
    for k, s in enumerate(lines):
        draw.text((8 + pad, 8 + pad + k * (size + 4)), s, fill=(255, 255, 255, 255), font=font)
    if key:
        kw = max(draw.textlength(label, font=font) for _, label in key) + 3 * pad + size
        kh = len(key) * (size + 4) + 2 * pad
        x0 = img.shape[1] - 8 - kw
        draw.rectangle([x0, 8, x0 + kw, 8 + kh], fill=(0, 0, 0, 150))
        for k, (rgba, label) in enumerate(key):
            y = 8 + pad + k * (size + 4)
            c = tuple(int(255 * v) for v in rgba[:3]) + (255,)
            draw.rectangle([x0 + pad, y + 2, x0 + pad + size - 4, y + size - 2], fill=c)
            draw.text((x0 + 2 * pad + size, y), label, fill=(255, 255, 255, 255), font=font)
    if scale:
        sw = draw.textlength(scale, font=font) + 2 * pad
        y0 = img.shape[0] - 8 - size - 2 * pad
        draw.rectangle([8, y0, 8 + sw, y0 + size + 2 * pad], fill=(0, 0, 0, 150))
        draw.text((8 + pad, y0 + pad), scale, fill=(255, 255, 255, 255), font=font)
    return np.asarray(im)


#: camera placements of `auvsim render --camera`
CAMERAS = ("follow", "overview")


class MissionRenderer:
    """Frames of one dataset trajectory (RGB uint8 [height, width, 3])."""

    def __init__(
        self,
        data,
        trajectory: str,
        width: int = 1280,
        height: int = 720,
        distance_m: float = 25.0,
        camera: str = "follow",
    ):
        import mujoco

        from auvsim.dynamics.world import World

        with open_dataset(data) as ds:
            self.cfg = ds.settings
            seabed = seabed_of_dataset(ds)
            if seabed is None:
                raise RenderError(
                    f"{data}: no seabed model in the dataset (an imported recording?); render needs a generated dataset"
                )
            arrays = ds.load(trajectory, groups=("truth", "dvl"))
        self.truth, self.dvl = arrays["truth"], arrays["dvl"]
        if camera not in CAMERAS:
            raise RenderError(f"--camera {camera!r}: one of {', '.join(CAMERAS)}")
        self.camera = camera
        self.world = World(self.cfg.dataset.vehicle, n=1, seabed=seabed, hydro=False, textured_seabed=True)
        self.length_m = float(self.world.vehicle.hydro["hydro_hull_length"])
        self.model, self.data = self.world.model, self.world.data
        self.model.vis.global_.offwidth = max(width, self.model.vis.global_.offwidth)
        self.model.vis.global_.offheight = max(height, self.model.vis.global_.offheight)
        self.model.vis.headlight.ambient[:] = (0.45, 0.45, 0.5)
        self.model.vis.headlight.diffuse[:] = (0.6, 0.6, 0.6)
        self.model.vis.rgba.fog[:] = (0.05, 0.18, 0.3, 1.0)  # underwater haze
        extent = float(self.model.stat.extent)  # MuJoCo's clipping planes are in units of the model's extent
        self.model.vis.map.znear, self.model.vis.map.zfar = 0.2 / extent, 2000.0 / extent  # 0.2 m to 2 km
        self.model.vis.map.fogstart, self.model.vis.map.fogend = 40.0 / extent, 400.0 / extent
        try:
            self.renderer = mujoco.Renderer(self.model, height, width, max_geom=2000)
        except Exception as exc:  # mujoco raises plain Exceptions for GL failures
            raise RenderError(f"no OpenGL context for offscreen rendering ({exc}); set MUJOCO_GL=egl") from None
        dvl = self.cfg.dvl.config
        self.beams_b, self.lever_b = beam_geometry(dvl)
        self.max_range = float(dvl.max_range_m)
        self.cam = mujoco.MjvCamera()
        self.cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.distance = distance_m
        self.opt = mujoco.MjvOption()

    def times(self, start_s: float, duration_s: float | None, fps: float) -> np.ndarray:
        t = self.truth["time_s"]
        end = t[-1] if duration_s is None else min(t[-1], start_s + duration_s)
        if not t[0] <= start_s < end:
            raise RenderError(f"--start {start_s:g} s is outside the trajectory [{t[0]:g}, {t[-1]:g}] s")
        return np.arange(start_s, end + 1e-9, 1.0 / fps)

    def frame(self, t_s: float) -> np.ndarray:
        import mujoco

        tr, dv = self.truth, self.dvl
        k = int(np.clip(np.searchsorted(tr["time_s"], t_s), 0, len(tr["time_s"]) - 1))
        pos, q = tr["pos_ned_m"][k], tr["q_nb"][k]
        self.world.set_state(pos_ned=pos, q_nb=q)
        mujoco.mj_forward(self.model, self.data)
        heading = float(tr["euler_rad"][k, 2])
        alt = float(tr["altitude_m"][k]) if "altitude_m" in tr else float("nan")
        seen = min(alt, 60.0) if np.isfinite(alt) else 20.0
        if self.camera == "follow":  # the vehicle large in the frame: 3 hull lengths behind and above
            self.cam.lookat[:] = frames.ned_to_mj(pos)
            self.cam.distance = 3.0 * self.length_m
            self.cam.elevation = -35.0  # the horizon stays out of the frame
        else:  # overview: the vehicle and its beam footprints, looking at mid-altitude from far enough away
            self.cam.lookat[:] = frames.ned_to_mj(pos + np.array([0.0, 0.0, 0.6 * seen]))
            self.cam.distance = max(self.distance, 2.2 * seen + 10.0)
            self.cam.elevation = -28.0
        # behind and to port of the vehicle, looking ahead 30 deg to starboard of its heading: MuJoCo's
        # azimuth is the direction the camera looks, in its NWU world from +x (north), counter-clockwise
        self.cam.azimuth = float(np.rad2deg(-heading)) - 30.0
        self.renderer.update_scene(self.data, camera=self.cam, scene_option=self.opt)
        scene = self.renderer.scene
        scene.flags[mujoco.mjtRndFlag.mjRND_FOG] = 1
        j = int(np.searchsorted(dv["measured_at_s"], t_s, side="right")) - 1
        valid = dv["beam_valid"][j].astype(bool) if j >= 0 else np.zeros(len(self.beams_b), bool)
        hits, rng, origin, dirs = beam_hits(self.model, self.data, pos, q, self.beams_b, self.lever_b, self.max_range)
        for i in range(len(dirs)):
            end = hits[i] if np.isfinite(rng[i]) else origin + dirs[i] * INVALID_STUB_M
            rgba = VALID_RGBA if valid[i] and np.isfinite(rng[i]) else INVALID_RGBA
            _connector(scene, origin, end, 0.08, rgba)
            if np.isfinite(rng[i]):
                _sphere(scene, end, 0.6, rgba)
        past = np.flatnonzero((tr["time_s"] <= t_s) & (tr["time_s"] >= t_s - 180.0))[::50]
        for a, b in zip(past[:-1], past[1:]):
            _connector(scene, tr["pos_ned_m"][a], tr["pos_ned_m"][b], 0.15, TRACK_RGBA)
        img = self.renderer.render()
        speed = float(np.linalg.norm(tr["v_b_mps"][k]))
        lock = bool(dv["bottom_lock"][j]) if j >= 0 else False
        return _overlay(
            img,
            [
                f"t {t_s:6.1f} s",
                f"depth {pos[2]:5.1f} m",
                f"altitude {alt:5.1f} m",
                f"speed {speed:4.2f} m/s",
                f"bottom lock {'yes' if lock else 'NO'}",
                f"beams valid {int(valid.sum())}/4",
            ],
            key=[(VALID_RGBA, "valid beam"), (INVALID_RGBA, "invalid beam"), (TRACK_RGBA, "track, last 180 s")],
            scale=f"vehicle {self.length_m:g} m long; seabed squares 10 m",
        )

    def close(self):
        self.renderer.close()


def encode(frames_iter, out: Path, fps: float, width: int, height: int) -> int:
    """Write RGB frames to an H.264 MP4 (PyAV); returns the frame count."""
    try:
        import av
    except ModuleNotFoundError:
        raise RenderError("encoding needs PyAV: pip install 'auvsim[render]'") from None
    tmp = out.with_name(out.name + ".partial" + out.suffix)
    n = 0
    with av.open(str(tmp), "w") as container:
        stream = container.add_stream("libx264", rate=int(round(fps)))
        stream.width, stream.height, stream.pix_fmt = width, height, "yuv420p"
        stream.options = {"crf": "23", "preset": "veryfast"}
        for img in frames_iter:
            for packet in stream.encode(av.VideoFrame.from_ndarray(img, format="rgb24")):
                container.mux(packet)
            n += 1
        for packet in stream.encode():
            container.mux(packet)
    os.replace(tmp, out)
    return n


def render(
    data, trajectory: str, out, width=1280, height=720, fps=20.0, start_s=0.0, duration_s=None, camera="follow"
) -> dict:
    out = Path(out)
    if width % 2 or height % 2 or width < 16 or height < 16:
        raise RenderError(f"--size {width}x{height}: width and height must be even and at least 16")
    if not 1 <= fps <= 60:
        raise RenderError(f"--fps {fps}: between 1 and 60")
    if out.suffix.lower() not in (".mp4", ".png"):
        raise RenderError(f"--out {out}: give an .mp4 file name (or .png for one still at --start)")
    r = MissionRenderer(data, trajectory, width, height, camera=camera)
    if out.suffix.lower() == ".png":
        try:
            r.times(start_s, None, fps)
            from PIL import Image

            Image.fromarray(r.frame(start_s)).save(out)
        finally:
            r.close()
        return {"file": str(out), "frames": 1, "at_s": start_s, "size": f"{width}x{height}"}
    try:
        ts = r.times(start_s, duration_s, fps)
        t0 = time.perf_counter()
        with console.progress(total=len(ts), desc="render", unit="frames") as bar:

            def frames_shown():
                for t in ts:
                    yield r.frame(t)
                    bar.update(1)

            n = encode(frames_shown(), out, fps, width, height)
        wall = time.perf_counter() - t0
    finally:
        r.close()
    return {
        "file": str(out),
        "frames": n,
        "seconds": round(n / fps, 2),
        "size": f"{width}x{height}",
        "wall_s": round(wall, 1),
        "frames_per_wall_s": round(n / wall, 1),
    }


def main(argv=None) -> int:
    ap = console.parser(prog="auvsim render", description=__doc__.split("\n\n")[0])
    src = ap.add_mutually_exclusive_group()
    src.add_argument("--data", help="a generated dataset .h5")
    src.add_argument("--preset", default="quick", help="generate this preset's trajectory first")
    ap.add_argument("--trajectory", default="0", help="trajectory id (000003) or index (3)")
    ap.add_argument("--duration", type=float, default=60.0, help="seconds of mission to render")
    ap.add_argument("--start", type=float, default=0.0)
    ap.add_argument("--fps", type=float, default=20.0)
    ap.add_argument("--size", default="1280x720", help="WIDTHxHEIGHT in pixels")
    ap.add_argument("--seed", type=int)
    ap.add_argument("--out", required=True, help="output .mp4 (or .png: one still at --start)")
    ap.add_argument(
        "--camera",
        choices=CAMERAS,
        default="follow",
        help="follow: 3 hull lengths behind and above the vehicle; overview: the vehicle and its beam footprints",
    )
    args = ap.parse_args(argv)
    try:
        try:
            w, h = (int(x) for x in args.size.lower().split("x"))
        except ValueError:
            raise RenderError(f"--size {args.size!r}: WIDTHxHEIGHT, e.g. 1280x720") from None
        tid = (
            f"{int(args.trajectory):06d}" if args.trajectory.isdigit() and len(args.trajectory) < 6 else args.trajectory
        )
        if args.data:
            summary = render(args.data, tid, args.out, w, h, args.fps, args.start, args.duration, args.camera)
        else:
            from auvsim.data.config import ConfigError, load_preset
            from auvsim.data.generate import generate

            try:
                cfg = load_preset(args.preset)
                cfg["dataset"]["trajectories"] = int(tid) + 1
                cfg["dataset"]["duration_s"] = float(args.start + args.duration)
                if args.seed is not None:
                    cfg["dataset"]["seed"] = args.seed
                with tempfile.TemporaryDirectory() as d:
                    p = Path(d) / "render.h5"
                    generate(cfg, p, progress=False)
                    summary = render(p, tid, args.out, w, h, args.fps, args.start, args.duration, args.camera)
            except ConfigError as exc:
                raise RenderError(str(exc)) from None
    except (RenderError, DatasetError) as exc:
        return console.error("auvsim render", exc)
    import json

    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
