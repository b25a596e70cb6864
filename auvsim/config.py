"""Dataset-generation configuration: presets (TOML in auvsim/presets/), overrides, validation.

The whole configuration is checked before any simulation starts: unknown
keys, wrong types and out-of-range values raise ConfigError naming the key
(e.g. "dvl.loss_probability: 1.5 is outside [0, 1]"). Sections:

  dataset  trajectories, duration_s, seed, vehicle, dt_s, truth_rate_hz, batch_size, split
  mission  speed_mps [lo, hi], depth_m [lo, hi], segment_s [lo, hi], maneuvers
  current  speed_mps [lo, hi], sigma_mps, tau_s (per trajectory: speed and direction drawn)
  waves    significant_height_m [lo, hi], peak_period_s [lo, hi], spread_deg, components
           (per trajectory: Hs, Tp and the mean direction drawn; default calm)
  seabed   the fields of terrain.SeabedConfig (one seabed per dataset; seed = dataset.seed)
  dvl      the fields of dvl.DVLConfig; outages as [[dvl.outages]] tables, burst as [dvl.burst]
  imu      preset (navigation_fog | tactical | consumer_mems) plus any imu.IMUConfig field
  depth    the fields of imu.DepthSensorConfig
"""
from __future__ import annotations

import copy
import dataclasses
import json
from importlib import resources
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from .dvl import BurstLoss, DVLConfig, Outage
from .imu import IMU_PRESETS, DepthSensorConfig, IMUConfig
from .maneuvers import MANEUVERS
from .sensors import SensorConfigError
from .terrain import SeabedConfig
from .vehicle import VehicleConfigError, resolve_vehicle_path


class ConfigError(ValueError):
    """A configuration that cannot be run; the message names the key."""


DATASET = {"trajectories": (int, 8, 1, 10 ** 6), "duration_s": (float, 400.0, 1.0, 86400.0),
           "seed": (int, 0, 0, 2 ** 63 - 1), "vehicle": (str, "snapir_a18d", None, None),
           "dt_s": (float, 0.01, 1e-4, 0.05), "truth_rate_hz": (float, 100.0, 0.1, 10000.0),
           "batch_size": (int, 16, 1, 4096), "split": (dict, {"train": 0.7, "val": 0.15, "test": 0.15}, None, None)}
MISSION = {"speed_mps": (list, [1.0, 2.5], 0.05, 5.0), "depth_m": (list, [5.0, 30.0], 0.0, 3000.0),
           "segment_s": (list, [30.0, 120.0], 1.0, 1e5), "maneuvers": (list, sorted(MANEUVERS), None, None)}
CURRENT = {"speed_mps": (list, [0.0, 0.3], 0.0, 5.0), "sigma_mps": (float, 0.02, 0.0, 2.0),
           "tau_s": (float, 600.0, 1e-3, 1e7)}
WAVES = {"significant_height_m": (list, [0.0, 0.0], 0.0, 20.0), "peak_period_s": (list, [6.0, 6.0], 1.0, 30.0),
         "spread_deg": (float, 30.0, 0.0, 180.0), "components": (int, 24, 1, 1000)}


def load_preset(name: str) -> dict:
    """The TOML preset shipped in auvsim/presets/NAME.toml, as a dict."""
    names = sorted(p.name[:-5] for p in resources.files("auvsim.presets").iterdir() if p.name.endswith(".toml"))
    if name not in names:
        raise ConfigError(f"unknown preset {name!r} (known: {names})")
    return tomllib.loads(resources.files("auvsim.presets").joinpath(f"{name}.toml").read_text())


def load_toml(path: str | Path) -> dict:
    p = Path(path)
    if not p.exists():
        raise ConfigError(f"config file {p} does not exist")
    try:
        return tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"config file {p} is not valid TOML: {exc}") from None


def apply_override(cfg: dict, assignment: str) -> None:
    """Apply 'section.key=value' (value in TOML syntax; bare words are strings)."""
    if "=" not in assignment:
        raise ConfigError(f"--set expects key=value, got {assignment!r}")
    key, raw = assignment.split("=", 1)
    parts = key.strip().split(".")
    if len(parts) < 2 or not all(parts):
        raise ConfigError(f"--set key must be section.key, got {key!r}")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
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
        if not isinstance(v, typ) or isinstance(v, bool):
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


def _dataclass_section(raw: dict, cls, section: str, nested: dict | None = None) -> dict:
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
        if isinstance(default, bool) and not isinstance(v, bool):
            raise ConfigError(f"{section}.{k}: expected true/false, got {v!r}")
        if isinstance(default, (int, float)) and not isinstance(default, bool) and \
                (isinstance(v, bool) or not isinstance(v, (int, float))):
            raise ConfigError(f"{section}.{k}: expected a number, got {v!r}")
        if isinstance(default, str) and not isinstance(v, str):
            raise ConfigError(f"{section}.{k}: expected a string, got {v!r}")
        if isinstance(default, tuple) and not isinstance(v, (list, tuple, int, float)):
            raise ConfigError(f"{section}.{k}: expected a list, got {v!r}")
    return dict(raw)


def validate_config(raw: dict) -> dict:
    """Check a configuration dict and return it normalised (defaults filled in)."""
    if not isinstance(raw, dict):
        raise ConfigError("configuration must be a table")
    sections = {"dataset", "mission", "current", "waves", "seabed", "dvl", "imu", "depth", "name"}
    unknown = sorted(set(raw) - sections)
    if unknown:
        raise ConfigError(f"unknown section(s) {unknown} (known: {sorted(sections - {'name'})})")
    cfg = {"name": str(raw.get("name", "custom"))}
    cfg["dataset"] = ds = _check_section(raw.get("dataset", {}), DATASET, "dataset")
    try:
        resolve_vehicle_path(ds["vehicle"])
    except VehicleConfigError as exc:
        raise ConfigError(f"dataset.vehicle: {exc}") from None
    split = ds["split"]
    if set(split) != {"train", "val", "test"} or not all(isinstance(x, (int, float)) and 0 <= x <= 1 for x in split.values()):
        raise ConfigError(f"dataset.split: needs train, val and test fractions in [0, 1], got {split}")
    if abs(sum(split.values()) - 1) > 1e-9:
        raise ConfigError(f"dataset.split: fractions must sum to 1, got {sum(split.values())}")
    steps = 1.0 / (ds["truth_rate_hz"] * ds["dt_s"])
    if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
        raise ConfigError(f"dataset.truth_rate_hz: {ds['truth_rate_hz']} Hz is not the simulation rate "
                          f"{1 / ds['dt_s']:g} Hz divided by an integer")
    cfg["mission"] = ms = _check_section(raw.get("mission", {}), MISSION, "mission")
    bad = sorted(set(ms["maneuvers"]) - set(MANEUVERS))
    if bad or not ms["maneuvers"]:
        raise ConfigError(f"mission.maneuvers: unknown {bad} (known: {sorted(MANEUVERS)})")
    cfg["current"] = _check_section(raw.get("current", {}), CURRENT, "current")
    cfg["waves"] = _check_section(raw.get("waves", {}), WAVES, "waves")
    try:
        sb = _dataclass_section(raw.get("seabed", {}), SeabedConfig, "seabed")
        sb.pop("seed", None)
        cfg["seabed"] = dataclasses.asdict(SeabedConfig(**sb, seed=ds["seed"]))
        dvl = _dataclass_section(raw.get("dvl", {}), DVLConfig, "dvl")
        cfg["dvl"] = dvl
        dvl_config(cfg).validate(duration_s=ds["duration_s"])
        imu = _dataclass_section(raw.get("imu", {}), IMUConfig, "imu", nested={"preset": None})
        if imu.get("preset", "navigation_fog") not in IMU_PRESETS:
            raise ConfigError(f"imu.preset: unknown {imu.get('preset')!r} (known: {sorted(IMU_PRESETS)})")
        cfg["imu"] = imu
        imu_config(cfg).validate()
        cfg["depth"] = _dataclass_section(raw.get("depth", {}), DepthSensorConfig, "depth")
        depth_config(cfg).validate()
    except (SensorConfigError, ValueError, TypeError) as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(str(exc)) from None
    sbc = cfg["seabed"]
    if sbc["kind"] in ("flat", "rough") and ms["depth_m"][1] > sbc["depth_m"] - 3 * sbc["roughness_m"] - 2:
        raise ConfigError(f"mission.depth_m: deepest mission depth {ms['depth_m'][1]} m would reach the "
                          f"seabed at {sbc['depth_m']} m")
    for name in ("imu", "depth"):
        rate = cfg[name].get("rate_hz", {"imu": 100.0, "depth": 10.0}[name])
        k = 1.0 / (rate * ds["dt_s"])
        if abs(k - round(k)) > 1e-6:
            raise ConfigError(f"{name}.rate_hz: {rate} Hz must divide the simulation rate {1 / ds['dt_s']:g} Hz")
    return cfg


def dvl_config(cfg: dict) -> DVLConfig:
    d = dict(cfg["dvl"])
    try:
        if "outages" in d:
            d["outages"] = tuple(Outage(float(o["start_s"]), float(o["end_s"]),
                                        o.get("beams", "all") if o.get("beams", "all") == "all" else tuple(o["beams"]))
                                 for o in d["outages"])
        if "burst" in d and d["burst"] is not None:
            d["burst"] = BurstLoss(**d["burst"])
    except (KeyError, TypeError) as exc:
        raise ConfigError(f"dvl.outages / dvl.burst: malformed entry ({exc})") from None
    for k in ("beam_azimuths_deg", "lever_arm_m", "mounting_rpy_deg", "misalignment_rpy_deg"):
        if k in d:
            d[k] = tuple(d[k])
    if isinstance(d.get("bias_mps"), list):
        d["bias_mps"] = tuple(d["bias_mps"])
    return DVLConfig(**d)


def imu_config(cfg: dict) -> IMUConfig:
    d = dict(cfg["imu"])
    base = IMU_PRESETS[d.pop("preset", "navigation_fog")]
    if "lever_arm_m" in d:
        d["lever_arm_m"] = tuple(d["lever_arm_m"])
    return dataclasses.replace(base, **d)


def depth_config(cfg: dict) -> DepthSensorConfig:
    d = dict(cfg["depth"])
    if "lever_arm_m" in d:
        d["lever_arm_m"] = tuple(d["lever_arm_m"])
    return DepthSensorConfig(**d)


def seabed_config(cfg: dict) -> SeabedConfig:
    return SeabedConfig(**cfg["seabed"])


def to_json(cfg: dict) -> str:
    return json.dumps(cfg, sort_keys=True)
