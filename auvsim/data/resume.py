"""What `generate --resume` may keep of an interrupted run's .partial file, checked before anything is kept.

A .partial is continued only when it was started by the same configuration (its JSON),
the same vehicle file (SHA-256 of its content, not its path: an edited file of the same
name is another vehicle) and the same dataset format version as this code writes. Each
finished trajectory is then read back whole: every chunk passes through HDF5's filters,
whose Fletcher-32 checksum fails on damaged bytes; a damaged trajectory is removed (and
so simulated again), with a warning naming it. Unfinished trajectories are removed too.
"""

from __future__ import annotations

import hashlib

import h5py

from auvsim import console
from auvsim.data.config import ConfigError
from auvsim.data.schema import FORMAT_VERSION
from auvsim.vehicles.loader import resolve_vehicle_path

LOG = console.logger("generate")


def vehicle_sha256(vehicle: str) -> str:
    """SHA-256 (hex) of the vehicle file a configuration names (dataset.vehicle)."""
    return hashlib.sha256(resolve_vehicle_path(vehicle).read_bytes()).hexdigest()


def stamp_partial(f: h5py.File, vehicle: str) -> None:
    """Record in a new file the vehicle file it is made with (dataset.vehicle): its text, so that the
    dataset describes its vehicle whatever becomes of the file, and its SHA-256, which a resume must
    match besides the configuration."""
    path = resolve_vehicle_path(vehicle)
    f.attrs["vehicle_sha256"] = hashlib.sha256(path.read_bytes()).hexdigest()
    f.attrs["vehicle_xml"] = path.read_text()


def _readable(group: h5py.Group) -> str | None:
    """None when every array of the group reads back (checksums pass), else what failed."""
    bad = []

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset) and not bad:
            try:
                obj[()]
            except OSError as exc:
                bad.append(f"{name}: {exc}")

    group.visititems(visit)
    return bad[0] if bad else None


def keep_verified(f: h5py.File, cfg_json: str, vehicle: str) -> list[str]:
    """Check a .partial opened for appending against this run (module doc): its configuration as
    stored (cfg_json) and its vehicle file (dataset.vehicle); remove what cannot be kept. Returns the
    ids of the trajectories removed as damaged. Raises ConfigError by name."""
    name = f.filename
    if f.attrs.get("config") != cfg_json:
        raise ConfigError(f"{name} was started with another configuration; cannot resume it")
    version = f.attrs.get("format_version")
    if version != FORMAT_VERSION:
        raise ConfigError(
            f"{name} was written in dataset format {version}, this code writes {FORMAT_VERSION}; "
            "cannot resume it (delete it to start over)"
        )
    have, want = f.attrs.get("vehicle_sha256"), vehicle_sha256(vehicle)
    if have != want:
        raise ConfigError(
            f"{name}: the vehicle file {vehicle} is not the one the run started with "
            f"(SHA-256 {str(have)[:12]}…, now {want[:12]}…); cannot resume it (delete it to start over)"
        )
    damaged = []
    for tid in list(f.get("trajectories", {})):
        g = f[f"trajectories/{tid}"]
        if not g.attrs.get("complete", False):
            del f[f"trajectories/{tid}"]
            continue
        why = _readable(g)
        if why is not None:
            LOG.warning(f"warning: trajectory {tid} of {name} is damaged ({why}); it is simulated again")
            del f[f"trajectories/{tid}"]
            damaged.append(tid)
    return damaged
