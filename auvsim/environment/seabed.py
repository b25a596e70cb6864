"""Seabed terrain: a seeded heightfield in the MuJoCo scene, and altitude queries.

Kinds: flat, sloped, rough (Gaussian random field), canyon (steep walls over
rough ground). `depth_m` is the NED depth of the reference seabed level; the
relief h(north, east) [m] is positive upwards, so the seabed lies at
z_NED = depth_m − h. The grid covers a square of side size_m centred on the
NED origin; its columns run north and its rows west (MuJoCo's x and y).
MuJoCo triangulates each cell along the diagonal from its lowest-index
corner (south-east) to the opposite one (north-west); `seabed_depth`
interpolates the same triangles, so altitudes agree with ray casts.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

KINDS = ("flat", "sloped", "rough", "canyon")
SEABED_GROUP = 1  # MuJoCo geom group of the seabed (vehicle geoms stay in group 0)


@dataclasses.dataclass(frozen=True)
class SeabedConfig:
    """Seabed parameters (SI; angles in degrees)."""

    kind: str = "flat"
    depth_m: float = 60.0  # NED depth of the reference level
    size_m: float = 3000.0  # side of the square grid
    resolution_m: float = 5.0  # grid spacing
    seed: int = 0
    slope_deg: float = 5.0  # sloped: rise angle towards slope_direction_deg
    slope_direction_deg: float = 0.0
    roughness_m: float = 1.0  # rough/canyon: RMS relief
    correlation_m: float = 40.0  # rough/canyon: correlation length
    canyon_depth_m: float = 30.0  # canyon: floor below the reference level
    canyon_width_m: float = 120.0  # canyon: floor width
    canyon_wall_m: float = 15.0  # canyon: horizontal extent of each wall (slope = depth/wall)

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"seabed.kind must be one of {KINDS}, got {self.kind!r}")
        for name in ("depth_m", "size_m", "resolution_m", "correlation_m", "canyon_width_m", "canyon_wall_m"):
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0:
                raise ValueError(f"seabed.{name} must be > 0, got {v}")
        for name in ("roughness_m", "canyon_depth_m"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise ValueError(f"seabed.{name} must be >= 0, got {v}")
        if not -80 < self.slope_deg < 80:
            raise ValueError(f"seabed.slope_deg must be in (-80, 80), got {self.slope_deg}")
        if self.size_m / self.resolution_m > 4000:
            raise ValueError(
                f"seabed: size_m / resolution_m = {self.size_m / self.resolution_m:.0f} exceeds 4000 cells per side"
            )


class Seabed:
    """A generated heightfield. Grid axes: north[j] (columns), west[i] (rows), as MuJoCo's x/y."""

    def __init__(self, config: SeabedConfig):
        self.config = c = config
        n = int(round(c.size_m / c.resolution_m)) + 1
        self.half = c.size_m / 2
        self.coords = np.linspace(-self.half, self.half, n)  # both axes [m]
        north = self.coords[None, :]
        west = self.coords[:, None]
        east = -west
        rng = np.random.default_rng(c.seed)
        h = np.zeros((n, n))
        if c.kind == "sloped":
            d = np.deg2rad(c.slope_direction_deg)
            h = np.tan(np.deg2rad(c.slope_deg)) * (north * np.cos(d) + east * np.sin(d))
        if c.kind in ("rough", "canyon"):
            h = h + self._random_field(rng, n, c.resolution_m, c.correlation_m, c.roughness_m)
        if c.kind == "canyon":
            ang = rng.uniform(0, np.pi)
            offset = rng.uniform(-0.1, 0.1) * c.size_m
            dist = np.abs(north * np.sin(ang) - east * np.cos(ang) - offset)
            frac = np.clip((c.canyon_width_m / 2 + c.canyon_wall_m - dist) / c.canyon_wall_m, 0.0, 1.0)
            h = h - c.canyon_depth_m * frac
        self.relief_m = h  # [rows = west, cols = north], positive up

    @classmethod
    def shared(cls, config: SeabedConfig) -> "Seabed":
        """The Seabed of `config`, made once per process and configuration (about 20 ms for a 400 x 400
        rough grid, otherwise paid by every batch of a dataset), its arrays read-only: the same object
        for every caller, so none may change it."""
        return _shared_seabed(config)

    @staticmethod
    def _random_field(rng, n, dx, corr, rms):
        """Gaussian random field with a Gaussian spectrum of correlation length corr [m]."""
        k = np.fft.fftfreq(n, d=dx) * 2 * np.pi
        kk = k[:, None] ** 2 + k[None, :] ** 2
        spec = np.exp(-kk * corr**2 / 4)
        f = np.fft.ifft2(np.fft.fft2(rng.standard_normal((n, n))) * spec).real
        s = f.std()
        return f * (rms / s) if s > 0 else f

    # ------------------------------------------------------------ MuJoCo
    def mjcf(self, textured: bool = False) -> tuple[str, str]:
        """(asset XML, worldbody XML) of the heightfield geom, in MuJoCo's NWU world; textured: a
        sand-toned 10 m checker on it (for pictures; nothing physical depends on it)."""
        h = self.relief_m
        lo, hi = float(h.min()), float(h.max())
        top = max(hi - lo, 1e-3)
        n = h.shape[0]
        half, top = float(self.half), float(top)
        asset = f'<hfield name="seabed" nrow="{n}" ncol="{n}" size="{half!r} {half!r} {top!r} 1.0"/>'
        z = float(lo - self.config.depth_m)  # MuJoCo z (up) of the lowest point
        look = 'rgba="0.45 0.4 0.3 1"'
        if textured:
            repeat = half / 10.0  # one checker square per 10 m
            asset += (
                '<texture name="seabed_sand" type="2d" builtin="checker" rgb1="0.62 0.55 0.42" '
                'rgb2="0.5 0.44 0.33" width="64" height="64"/>'
                f'<material name="seabed_sand" texture="seabed_sand" texrepeat="{repeat!r} {repeat!r}" '
                'specular="0.05" reflectance="0"/>'
            )
            look = 'material="seabed_sand"'
        body = (
            f'<geom name="seabed" type="hfield" hfield="seabed" pos="0 0 {z!r}" '
            f'group="{SEABED_GROUP}" contype="0" conaffinity="0" {look}/>'
        )
        return asset, body

    def normalized_elevation(self) -> np.ndarray:
        """Row-major elevation in [0, 1] for MuJoCo's hfield_data."""
        h = self.relief_m
        rng = h.max() - h.min()
        return ((h - h.min()) / rng).ravel() if rng > 0 else np.zeros(h.size)

    # ------------------------------------------------------------ queries
    def seabed_depth(self, north_m, east_m) -> np.ndarray:
        """NED depth [m] of the seabed under (north, east) [m]; NaN outside the grid."""
        north_m = np.asarray(north_m, float)
        west_m = -np.asarray(east_m, float)
        d = self.coords[1] - self.coords[0]
        fx = (north_m + self.half) / d
        fy = (west_m + self.half) / d
        n = len(self.coords)
        inside = (fx >= 0) & (fx <= n - 1) & (fy >= 0) & (fy <= n - 1)
        j = np.clip(np.floor(fx).astype(int), 0, n - 2)
        i = np.clip(np.floor(fy).astype(int), 0, n - 2)
        ax, ay = np.clip(fx - j, 0, 1), np.clip(fy - i, 0, 1)
        H = self.relief_m
        h00, h10, h01, h11 = H[i, j], H[i, j + 1], H[i + 1, j], H[i + 1, j + 1]
        lower = ax >= ay  # triangle (00, 10, 11), else (00, 01, 11)
        h = np.where(lower, h00 + ax * (h10 - h00) + ay * (h11 - h10), h00 + ay * (h01 - h00) + ax * (h11 - h01))
        return np.where(inside, self.config.depth_m - h, np.nan)

    def altitude(self, pos_ned) -> np.ndarray:
        """Vertical distance [m] from NED positions [..., 3] down to the seabed (NaN off the grid)."""
        pos_ned = np.asarray(pos_ned, float)
        return self.seabed_depth(pos_ned[..., 0], pos_ned[..., 1]) - pos_ned[..., 2]

    def max_slope_deg(self) -> float:
        """Steepest slope of the grid [deg]."""
        d = self.coords[1] - self.coords[0]
        gy, gx = np.gradient(self.relief_m, d)
        return float(np.rad2deg(np.arctan(np.hypot(gx, gy).max())))


def seabed_of_dataset(ds) -> Seabed | None:
    """The seabed a generated dataset was simulated over, rebuilt from the parameters and seed in
    its stored configuration (one seabed per dataset; positions in truth/pos_ned_m lie on its grid).
    `ds`: an open auvsim.data.reader.Dataset. None for imported recordings, which have no seabed model."""
    params = ds.config.get("seabed")
    return None if params is None else Seabed(SeabedConfig(**params))


@functools.lru_cache(maxsize=4)
def _shared_seabed(config: SeabedConfig) -> Seabed:
    bed = Seabed(config)
    for value in vars(bed).values():
        if isinstance(value, np.ndarray):
            value.flags.writeable = False
    return bed
