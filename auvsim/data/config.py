"""Dataset-generation configuration: presets (TOML in auvsim/data/presets/), overrides, validation.

The whole configuration is checked before any simulation starts: unknown
keys, wrong types and out-of-range values raise ConfigError naming the key
(e.g. "dvl.loss_probability: 1.5 is outside [0, 1]"). Sections:

  dataset  trajectories, duration_s, seed, vehicle, dt_s, truth_rate_hz, batch_size, split,
           compression (gzip | lzf | none), compression_level (gzip 0-9), float32 (truth and IMU
           arrays stored as float32; time stays float64)
  mission  speed_mps [lo, hi], depth_m [lo, hi], segment_s [lo, hi], maneuvers
  current  speed_mps [lo, hi], sigma_mps, tau_s (per trajectory: speed and direction drawn)
  waves    significant_height_m [lo, hi], peak_period_s [lo, hi], spread_deg, components
           (per trajectory: Hs, Tp and the mean direction drawn; default calm)
  seabed   the fields of terrain.SeabedConfig (one seabed per dataset; seed = dataset.seed)
  dvl      the fields of dvl.DVLConfig; outages as [[dvl.outages]] tables, burst as [dvl.burst];
           latency_s, scale_factor as [min, max] and lever_arm_m, misalignment_rpy_deg,
           axis_noise_mps with [min, max] elements: drawn per trajectory (DVL_RANGE_KEYS)
  imu      preset (navigation_fog | tactical | consumer_mems) plus any imu.IMUConfig field
  depth    the fields of imu.DepthSensorConfig

build_config() checks a configuration dict (a preset, a file, --set overrides) once, at the top,
and returns a DatasetConfig: a frozen tree of typed sections (DatasetSection, MissionSection,
CurrentSection, WaveSection, SeabedConfig, DVLSection, IMUConfig, DepthSensorConfig) that
generation passes down; no layer below re-reads the dict. Its `stored` dict (JSON in a dataset's
`config` attribute) is the normalised configuration; DatasetConfig.from_stored types one read back.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
from importlib import resources
from pathlib import Path

import numpy as np

from auvsim import tomlio
from auvsim.data.errors import ConfigError  # noqa: F401  (defined there, named here too)
from auvsim.dynamics.steady import surge_speed
from auvsim.environment.seabed import SeabedConfig
from auvsim.guidance.autopilot import gains_for
from auvsim.guidance.maneuvers import MissionError, random_kinds, validate_mission
from auvsim.sensors.common import SensorConfigError
from auvsim.sensors.dvl import BurstLoss, DVLConfig, Outage
from auvsim.sensors.imu import IMU_PRESETS, DepthSensorConfig, IMUConfig
from auvsim.vehicles.loader import VehicleConfigError, load_vehicle

DATASET = {
    "trajectories": (int, 8, 1, 10**6),
    "duration_s": (float, 400.0, 1.0, 86400.0),
    "seed": (int, 0, 0, 2**63 - 1),
    "vehicle": (str, "snapir_a18d", None, None),
    "dt_s": (float, 0.01, 1e-4, 0.05),
    "truth_rate_hz": (float, 100.0, 0.1, 10000.0),
    "batch_size": (int, 16, 1, 4096),
    "split": (dict, {"train": 0.7, "val": 0.15, "test": 0.15}, None, None),
    "compression": (str, "gzip", None, None),
    "compression_level": (int, 1, 0, 9),
    "float32": (bool, False, None, None),
}
#: HDF5 compression of stored arrays (dataset.compression); gzip takes dataset.compression_level
COMPRESSIONS = ("gzip", "lzf", "none")
MISSION = {
    "speed_mps": (list, [1.0, 2.5], 0.05, 5.0),
    "depth_m": (list, [5.0, 30.0], 0.0, 3000.0),
    "segment_s": (list, [30.0, 120.0], 1.0, 1e5),
    "maneuvers": (list, sorted(random_kinds(default_only=True)), None, None),
    "missions": (list, [], None, None),
}
CURRENT = {
    "speed_mps": (list, [0.0, 0.3], 0.0, 5.0),
    "sigma_mps": (float, 0.02, 0.0, 2.0),
    "tau_s": (float, 600.0, 1e-3, 1e7),
}
WAVES = {
    "significant_height_m": (list, [0.0, 0.0], 0.0, 20.0),
    "peak_period_s": (list, [6.0, 6.0], 1.0, 30.0),
    "spread_deg": (float, 30.0, 0.0, 180.0),
    "components": (int, 24, 1, 1000),
}


@dataclasses.dataclass(frozen=True)
class DatasetSection:
    """[dataset]: how many trajectories, how long, which vehicle, the rates [s, Hz] and the storage."""

    trajectories: int
    duration_s: float
    seed: int
    vehicle: str
    dt_s: float
    truth_rate_hz: float
    batch_size: int
    split: dict  # {"train" | "val" | "test": fraction}
    compression: str = "gzip"  # defaults: what files written before these keys existed used
    compression_level: int = 1
    float32: bool = False

    @property
    def record_every(self) -> int:
        """Simulation steps per stored truth sample."""
        return int(round(1.0 / (self.truth_rate_hz * self.dt_s)))

    @property
    def control_every(self) -> int:
        """Simulation steps per autopilot update (10 Hz)."""
        return max(1, int(round(0.1 / self.dt_s)))


@dataclasses.dataclass(frozen=True)
class MissionSection:
    """[mission]: the ranges random missions draw from [m/s, m, s], or the explicit missions."""

    speed_mps: tuple
    depth_m: tuple
    segment_s: tuple
    maneuvers: tuple
    missions: tuple = ()  # validated mission dicts; trajectory j flies missions[j % len]


@dataclasses.dataclass(frozen=True)
class CurrentSection:
    """[current]: speed range [m/s] drawn per trajectory, its fluctuation σ [m/s] and time constant [s]."""

    speed_mps: tuple
    sigma_mps: float
    tau_s: float


@dataclasses.dataclass(frozen=True)
class WaveSection:
    """[waves]: Hs [m] and Tp [s] ranges drawn per trajectory, directional spread [deg], components."""

    significant_height_m: tuple
    peak_period_s: tuple
    spread_deg: float
    components: int


@dataclasses.dataclass(frozen=True)
class DVLSection:
    """[dvl]: the DVL's configuration (terms given as ranges at their lower ends), the ranges drawn
    per trajectory ({key: (lo, hi)}, DVL_RANGE_KEYS) and the latency bounds on the simulation grid [s]."""

    config: DVLConfig
    error_ranges: dict
    latency_range_s: tuple


@dataclasses.dataclass(frozen=True)
class DatasetConfig:
    """A checked dataset configuration, typed (build_config). `stored` is the normalised dict."""

    name: str
    dataset: DatasetSection
    mission: MissionSection
    current: CurrentSection
    waves: WaveSection
    seabed: SeabedConfig
    dvl: DVLSection
    imu: IMUConfig
    depth: DepthSensorConfig
    stored: dict = dataclasses.field(repr=False, compare=False)
    stored_json: str = dataclasses.field(repr=False, compare=False)  # as in a dataset's `config` attribute

    @classmethod
    def _typed(
        cls, cfg: dict, seabed: SeabedConfig, ranges: dict, dvl: DVLConfig, imu: IMUConfig, depth: DepthSensorConfig
    ):
        ds, ms = cfg["dataset"], cfg["mission"]
        mission = MissionSection(
            *(tuple(ms[k]) for k in ("speed_mps", "depth_m", "segment_s", "maneuvers")),
            missions=tuple(ms.get("missions", ())),
        )
        return cls(
            name=cfg["name"],
            dataset=DatasetSection(**ds),
            mission=mission,
            current=CurrentSection(
                tuple(cfg["current"]["speed_mps"]), cfg["current"]["sigma_mps"], cfg["current"]["tau_s"]
            ),
            waves=WaveSection(**{k: tuple(v) if isinstance(v, list) else v for k, v in cfg["waves"].items()}),
            seabed=seabed,
            dvl=DVLSection(dvl, ranges, latency_grid_range(ranges, dvl.latency_s, ds["dt_s"])),
            imu=imu,
            depth=depth,
            stored=cfg,
            stored_json=json.dumps(cfg, sort_keys=True),
        )

    @classmethod
    def from_stored(cls, cfg: dict) -> DatasetConfig:
        """The typed form of a configuration read back from a dataset (already checked when written; one
        written by an older version, which lacks a section or key, is checked again, defaults filled)."""
        try:
            ranges = dvl_error_ranges(cfg)
            dvl, imu, depth = _dvl_config(cfg, ranges), _imu_config(cfg), _depth_config(cfg)
            return cls._typed(cfg, SeabedConfig(**cfg["seabed"]), ranges, dvl, imu, depth)
        except (KeyError, TypeError):
            return build_config(cfg)


def preset_names() -> list[str]:
    """The presets shipped in auvsim/data/presets."""
    return sorted(p.name[:-5] for p in resources.files("auvsim.data.presets").iterdir() if p.name.endswith(".toml"))


def load_preset(name: str) -> dict:
    """The TOML preset shipped in auvsim/data/presets/NAME.toml, as a dict."""
    names = preset_names()
    if name not in names:
        raise ConfigError(f"unknown preset {name!r} (known: {names})")
    return tomlio.loads(resources.files("auvsim.data.presets").joinpath(f"{name}.toml").read_text())


def load_toml(path: str | Path) -> dict:
    return tomlio.read(path, "config file", ConfigError)


def apply_override(cfg: dict, assignment: str) -> None:
    """Apply 'section.key=value' (value in TOML syntax; bare words are strings)."""
    if "=" not in assignment:
        raise ConfigError(f"--set expects key=value, got {assignment!r}")
    key, raw = assignment.split("=", 1)
    parts = key.strip().split(".")
    if len(parts) < 2 or not all(parts):
        raise ConfigError(f"--set key must be section.key, got {key!r}")
    try:
        value = tomlio.loads(f"v = {raw}")["v"]
    except tomlio.TOMLDecodeError:
        value = raw
    d = cfg
    for p in parts[:-1]:
        d = d.setdefault(p, {})
        if not isinstance(d, dict):
            raise ConfigError(f"--set {key}: {p} is not a section")
    d[parts[-1]] = value


def _check_section(raw: dict, schema: dict, section: str) -> dict:
    if not isinstance(raw, dict):
        raise ConfigError(f"{section}: expected a table, got {type(raw).__name__}")
    unknown = sorted(set(raw) - set(schema))
    if unknown:
        raise ConfigError(f"{section}: unknown key(s) {unknown} (known: {sorted(schema)})")
    out = {}
    for key, (typ, default, lo, hi) in schema.items():
        where = f"{section}.{key}"
        v = raw.get(key, copy.deepcopy(default))
        if typ is float and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        if typ is int and isinstance(v, float) and v.is_integer():
            v = int(v)
        if not isinstance(v, typ) or (isinstance(v, bool) and typ is not bool):
            raise ConfigError(f"{where}: expected {typ.__name__}, got {type(v).__name__} {v!r}")
        if typ in (int, float) and lo is not None and not lo <= v <= hi:
            raise ConfigError(f"{where}: {v} is outside [{lo}, {hi}]")
        if typ is list and lo is not None:
            if len(v) != 2 or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
                raise ConfigError(f"{where}: expected [low, high], got {v!r}")
            v = [float(x) for x in v]
            if not lo <= v[0] <= v[1] <= hi:
                raise ConfigError(f"{where}: need {lo} <= low <= high <= {hi}, got {v}")
        out[key] = v
    return out


def _dataclass_section(raw: dict, cls, section: str, nested: dict | None = None, ranged=()) -> dict:
    if not isinstance(raw, dict):
        raise ConfigError(f"{section}: expected a table, got {type(raw).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    extra = set(nested or {})
    unknown = sorted(set(raw) - set(fields) - extra)
    if unknown:
        raise ConfigError(f"{section}: unknown key(s) {unknown} (known: {sorted(fields)})")
    for k, v in raw.items():
        f = fields.get(k)
        if f is None:
            continue
        default = f.default
        if k in ranged and _is_pair(v):
            continue  # a [min, max] range of a scalar (checked by dvl_error_ranges)
        if isinstance(default, bool) and not isinstance(v, bool):
            raise ConfigError(f"{section}.{k}: expected true/false, got {v!r}")
        if (
            isinstance(default, (int, float))
            and not isinstance(default, bool)
            and (isinstance(v, bool) or not isinstance(v, (int, float)))
        ):
            raise ConfigError(f"{section}.{k}: expected a number, got {v!r}")
        if isinstance(default, str) and not isinstance(v, str):
            raise ConfigError(f"{section}.{k}: expected a string, got {v!r}")
        if isinstance(default, tuple) and not isinstance(v, (list, tuple, int, float)):
            raise ConfigError(f"{section}.{k}: expected a list, got {v!r}")
        if (
            isinstance(default, tuple)
            and isinstance(v, (list, tuple))
            and default
            and all(isinstance(d, (int, float)) for d in default)
        ):

            def number(x):
                return isinstance(x, (int, float)) and not isinstance(x, bool)

            if not all(number(x) or (isinstance(x, (list, tuple)) and all(map(number, x))) for x in v):
                raise ConfigError(f"{section}.{k}: expected numbers or [min, max] pairs, got {v!r}")
    return dict(raw)


def validate_config(raw: dict) -> dict:
    """Check a configuration dict and return it normalised (defaults filled in): build_config's
    `stored` dict."""
    return build_config(raw).stored


def build_config(raw: dict | DatasetConfig) -> DatasetConfig:
    """Check a configuration dict once and return it typed (a DatasetConfig is returned as it is)."""
    if isinstance(raw, DatasetConfig):
        return raw
    if not isinstance(raw, dict):
        raise ConfigError("configuration must be a table")
    sections = {"dataset", "mission", "current", "waves", "seabed", "dvl", "imu", "depth", "name"}
    unknown = sorted(set(raw) - sections)
    if unknown:
        raise ConfigError(f"unknown section(s) {unknown} (known: {sorted(sections - {'name'})})")
    _refuse_non_finite(raw, "")
    cfg = {"name": str(raw.get("name", "custom"))}
    cfg["dataset"] = ds = _check_section(raw.get("dataset", {}), DATASET, "dataset")
    try:
        veh = load_vehicle(ds["vehicle"])  # the whole file is checked here, not in a worker
        surge_speed(veh, veh.max_rpm)  # and that its propeller and drag give a top speed
        gains_for(veh)  # and that its autopilot has gains
    except (VehicleConfigError, ValueError) as exc:
        raise ConfigError(f"dataset.vehicle: {exc}") from None
    split = ds["split"]
    if set(split) != {"train", "val", "test"} or not all(
        isinstance(x, (int, float)) and 0 <= x <= 1 for x in split.values()
    ):
        raise ConfigError(f"dataset.split: needs train, val and test fractions in [0, 1], got {split}")
    if abs(sum(split.values()) - 1) > 1e-9:
        raise ConfigError(f"dataset.split: fractions must sum to 1, got {sum(split.values())}")
    if ds["compression"] not in COMPRESSIONS:
        raise ConfigError(f"dataset.compression: {ds['compression']!r} is not one of {list(COMPRESSIONS)}")
    steps = 1.0 / (ds["truth_rate_hz"] * ds["dt_s"])
    if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
        raise ConfigError(
            f"dataset.truth_rate_hz: {ds['truth_rate_hz']} Hz is not the simulation rate "
            f"{1 / ds['dt_s']:g} Hz divided by an integer"
        )
    cfg["mission"] = ms = _check_section(raw.get("mission", {}), MISSION, "mission")
    if not all(isinstance(m, str) for m in ms["maneuvers"]):
        raise ConfigError(f"mission.maneuvers: expected a list of maneuver names, got {ms['maneuvers']!r}")
    bad = sorted(set(ms["maneuvers"]) - set(random_kinds()))
    if bad or not ms["maneuvers"]:
        raise ConfigError(
            f"mission.maneuvers: unknown {bad} (those a random mission can draw: {sorted(random_kinds())})"
        )
    # explicit missions (a mission file: generate.py --mission) replace the random ones; trajectory j
    # flies missions[j % len(missions)]. Absent from the stored configuration when there are none.
    missions = ms.pop("missions")
    if missions:
        checked = []
        for i, m in enumerate(missions):
            try:
                checked.append(validate_mission(m))
            except MissionError as exc:
                raise ConfigError(f"mission.missions[{i}]: {exc}") from None
        ms["missions"] = checked
    cfg["current"] = _check_section(raw.get("current", {}), CURRENT, "current")
    cfg["waves"] = _check_section(raw.get("waves", {}), WAVES, "waves")
    try:
        sb = _dataclass_section(raw.get("seabed", {}), SeabedConfig, "seabed")
        sb.pop("seed", None)
        seabed = SeabedConfig(**sb, seed=ds["seed"])
        cfg["seabed"] = dataclasses.asdict(seabed)
        dvl = _dataclass_section(raw.get("dvl", {}), DVLConfig, "dvl", ranged=("latency_s", "scale_factor"))
        cfg["dvl"] = dvl
        ranges = dvl_error_ranges(cfg)
        dvl_lo, dvl_hi = _dvl_config(cfg, ranges, "lo"), _dvl_config(cfg, ranges, "hi")
        for end in (dvl_lo, dvl_hi):  # both ends of every range must be valid values
            end.validate(duration_s=ds["duration_s"])
        if "latency_s" in ranges and np.subtract(*latency_grid_range(ranges, 0.0, ds["dt_s"])) > 0:
            raise ConfigError(f"dvl.latency_s: the range {dvl['latency_s']} holds no multiple of dataset.dt_s")
        imu = _dataclass_section(raw.get("imu", {}), IMUConfig, "imu", nested={"preset": None})
        if imu.get("preset", "navigation_fog") not in IMU_PRESETS:
            raise ConfigError(f"imu.preset: unknown {imu.get('preset')!r} (known: {sorted(IMU_PRESETS)})")
        cfg["imu"] = imu
        imu_cfg = _imu_config(cfg)
        imu_cfg.validate()
        cfg["depth"] = _dataclass_section(raw.get("depth", {}), DepthSensorConfig, "depth")
        depth_cfg = _depth_config(cfg)
        depth_cfg.validate()
    except (SensorConfigError, ValueError, TypeError) as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(str(exc)) from None
    sbc = cfg["seabed"]
    deepest, what = ms["depth_m"][1], "mission.depth_m"
    if "missions" in ms:
        deepest = max(max([m["start"]["depth_m"]] + [g["depth_m"] for g in m["segments"]]) for m in ms["missions"])
        what = "mission.missions"
    if sbc["kind"] in ("flat", "rough") and deepest > sbc["depth_m"] - 3 * sbc["roughness_m"] - 2:
        raise ConfigError(f"{what}: deepest mission depth {deepest} m would reach the seabed at {sbc['depth_m']} m")
    for name in ("imu", "depth", "dvl"):
        rate = cfg[name].get("rate_hz", {"imu": 100.0, "depth": 10.0, "dvl": 1.0}[name])
        k = 1.0 / (rate * ds["dt_s"])
        if abs(k - round(k)) > 1e-6:
            raise ConfigError(f"{name}.rate_hz: {rate} Hz must divide the simulation rate {1 / ds['dt_s']:g} Hz")
    return DatasetConfig._typed(cfg, seabed, ranges, dvl_lo, imu_cfg, depth_cfg)


#: DVL error terms that a configuration may give as [min, max] ranges, drawn per trajectory
#: (uniform; the latency on the simulation grid): key -> number of values
DVL_RANGE_KEYS = {"latency_s": 1, "scale_factor": 1, "lever_arm_m": 3, "misalignment_rpy_deg": 3, "axis_noise_mps": 3}


def _refuse_non_finite(x, where: str) -> None:
    """NaN or infinity anywhere in a configuration (TOML allows both) is refused by key."""
    if isinstance(x, dict):
        for k, v in x.items():
            _refuse_non_finite(v, f"{where}.{k}" if where else str(k))
    elif isinstance(x, (list, tuple)):
        for i, v in enumerate(x):
            _refuse_non_finite(v, f"{where}[{i}]")
    elif isinstance(x, float) and not np.isfinite(x):
        raise ConfigError(f"{where}: {x} is not a finite number")


def seabed_warnings(cfg: DatasetConfig) -> list[str]:
    """Configurations that run but give data the user may not expect (printed by generate.py)."""
    out = []
    sb, ms, ds = cfg.seabed, cfg.mission, cfg.dataset
    max_range = cfg.dvl.config.max_range_m
    reach = min(sb.size_m / 2, ms.speed_mps[1] * ds.duration_s)
    floor = sb.depth_m + (sb.canyon_depth_m if sb.kind == "canyon" else 0.0)
    if floor - ms.depth_m[0] > max_range:
        out.append(
            f"seabed.depth_m: the seabed ({floor:g} m) lies more than dvl.max_range_m = {max_range:g} m "
            f"below the shallowest mission depth ({ms.depth_m[0]:g} m): the DVL loses bottom lock there"
        )
    if sb.kind == "sloped":
        shallowest = sb.depth_m - np.tan(np.deg2rad(abs(sb.slope_deg))) * reach
        if shallowest < ms.depth_m[1] + 2:
            out.append(
                f"seabed.slope_deg: within {reach:g} m of the start the {sb.slope_deg:g} deg slope rises to "
                f"{shallowest:.0f} m, above the deepest mission depth {ms.depth_m[1]:g} m: a vehicle may "
                "pass through the seabed (check the altitude in the data)"
            )
    if ms.speed_mps[1] * ds.duration_s > sb.size_m / 2:
        out.append(
            f"seabed.size_m: a vehicle at {ms.speed_mps[1]:g} m/s for {ds.duration_s:g} s may "
            f"leave the {sb.size_m:g} m seabed grid (beyond it there is no seabed: no bottom lock)"
        )
    return out


def _is_pair(x) -> bool:
    return (
        isinstance(x, (list, tuple))
        and len(x) == 2
        and all(isinstance(e, (int, float)) and not isinstance(e, bool) for e in x)
    )


def dvl_error_ranges(cfg: dict) -> dict:
    """{key: (lo [k], hi [k])} for the DVL error terms given as ranges in cfg["dvl"]: a scalar key
    as [min, max], a 3-vector key with any element as [min, max] (fixed elements as themselves)."""
    out = {}
    for key, k in DVL_RANGE_KEYS.items():
        v = cfg["dvl"].get(key)
        if v is None:
            continue
        if k == 1 and _is_pair(v):
            lo, hi = [float(v[0])], [float(v[1])]
        elif k == 3 and isinstance(v, (list, tuple)) and len(v) == 3 and any(_is_pair(e) for e in v):
            lo = [float(e[0]) if _is_pair(e) else e for e in v]
            hi = [float(e[1]) if _is_pair(e) else e for e in v]
        else:
            continue
        if not all(isinstance(e, (int, float)) and not isinstance(e, bool) for e in lo + hi):
            raise ConfigError(f"dvl.{key}: expected numbers or [min, max] pairs, got {v!r}")
        if any(a > b for a, b in zip(lo, hi)):
            raise ConfigError(f"dvl.{key}: need min <= max in every [min, max], got {v!r}")
        out[key] = (lo, hi)
    return out


def draw_dvl_errors(ranges: dict, rng, dt_s: float) -> dict:
    """One trajectory's DVL error terms drawn uniformly from `ranges` (dvl_error_ranges); the latency
    on the simulation grid (an integer number of steps dt_s within the range)."""
    out = {}
    for key in DVL_RANGE_KEYS:
        if key not in ranges:
            continue
        lo, hi = (np.asarray(x, float) for x in ranges[key])
        if key == "latency_s":
            k_lo, k_hi = math.ceil(lo[0] / dt_s - 1e-9), math.floor(hi[0] / dt_s + 1e-9)
            out[key] = float(int(rng.integers(k_lo, k_hi + 1)) * dt_s)
        else:
            x = lo + (hi - lo) * rng.uniform(size=lo.size)
            out[key] = float(x[0]) if DVL_RANGE_KEYS[key] == 1 else [float(e) for e in x]
    return out


def latency_grid_range(ranges: dict, base_latency_s: float, dt_s: float) -> tuple:
    """(lo, hi) latency bounds [s] on the simulation grid, for the DVL schedule."""
    if "latency_s" not in ranges:
        return (base_latency_s, base_latency_s)
    (lo,), (hi,) = ranges["latency_s"]
    return (math.ceil(lo / dt_s - 1e-9) * dt_s, math.floor(hi / dt_s + 1e-9) * dt_s)


def _dvl_config(cfg: dict, ranges: dict, bound: str = "lo") -> DVLConfig:
    """The [dvl] section as a DVLConfig; terms given as ranges take their lower (bound="lo") or
    upper ("hi") ends (per-trajectory values come from draw_dvl_errors)."""
    d = dict(cfg["dvl"])
    for key, (lo, hi) in ranges.items():
        v = lo if bound == "lo" else hi
        d[key] = v[0] if DVL_RANGE_KEYS[key] == 1 else list(v)
    try:
        if "outages" in d:
            d["outages"] = tuple(
                Outage(
                    float(o["start_s"]),
                    float(o["end_s"]),
                    o.get("beams", "all") if o.get("beams", "all") == "all" else tuple(o["beams"]),
                )
                for o in d["outages"]
            )
        if "burst" in d and d["burst"] is not None:
            d["burst"] = BurstLoss(**d["burst"])
    except (KeyError, TypeError) as exc:
        raise ConfigError(f"dvl.outages / dvl.burst: malformed entry ({exc})") from None
    for k in ("beam_azimuths_deg", "lever_arm_m", "mounting_rpy_deg", "misalignment_rpy_deg", "axis_noise_mps"):
        if k in d:
            d[k] = tuple(d[k])
    if isinstance(d.get("bias_mps"), list):
        d["bias_mps"] = tuple(d["bias_mps"])
    return DVLConfig(**d)


def _imu_config(cfg: dict) -> IMUConfig:
    d = dict(cfg["imu"])
    base = IMU_PRESETS[d.pop("preset", "navigation_fog")]
    if "lever_arm_m" in d:
        d["lever_arm_m"] = tuple(d["lever_arm_m"])
    return dataclasses.replace(base, **d)


def _depth_config(cfg: dict) -> DepthSensorConfig:
    d = dict(cfg["depth"])
    if "lever_arm_m" in d:
        d["lever_arm_m"] = tuple(d["lever_arm_m"])
    return DepthSensorConfig(**d)
