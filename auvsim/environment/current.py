"""Ocean current in NED: constant, or slowly varying as a first-order Gauss–Markov process.

The current is horizontal (no vertical component) and held constant over each
simulation step (the hydrodynamics treat it as irrotational and constant in NED
within a step). Velocities are NED [m/s], one row per vehicle.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from auvsim.rng import BlockNormals, generators, vehicle_seeds


@dataclasses.dataclass(frozen=True)
class CurrentConfig:
    """Mean speed [m/s] and direction the current flows towards [deg from north],
    plus Gauss–Markov deviation σ [m/s] per horizontal axis and correlation time τ [s]
    (σ = 0 gives a constant current)."""

    speed_mps: float = 0.0
    direction_deg: float = 0.0
    sigma_mps: float = 0.0
    tau_s: float = 600.0

    def __post_init__(self):
        for name in ("speed_mps", "sigma_mps"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise ValueError(f"current.{name} must be a finite number >= 0, got {v}")
        if not np.isfinite(self.tau_s) or self.tau_s <= 0:
            raise ValueError(f"current.tau_s must be > 0, got {self.tau_s}")
        if not np.isfinite(self.direction_deg):
            raise ValueError(f"current.direction_deg must be finite, got {self.direction_deg}")


class OceanCurrent:
    """Current velocity v_c [N, 3] in NED [m/s] for N vehicles, advanced with `step(dt)`.

    seeds: one seed per vehicle (its stream does not depend on the batch), or one
    seed from which per-vehicle seeds are derived."""

    def __init__(self, configs: list[CurrentConfig], seeds=0):
        self.configs = list(configs)
        n = len(self.configs)
        psi = np.deg2rad([c.direction_deg for c in self.configs])
        spd = np.array([c.speed_mps for c in self.configs])
        self.mean_ned = np.zeros((n, 3))
        self.mean_ned[:, 0] = spd * np.cos(psi)
        self.mean_ned[:, 1] = spd * np.sin(psi)
        self.sigma = np.array([c.sigma_mps for c in self.configs])
        self.tau = np.array([c.tau_s for c in self.configs])
        if np.isscalar(seeds) or isinstance(seeds, np.random.SeedSequence):
            seeds = vehicle_seeds(seeds, n)
        if len(seeds) != n:
            raise ValueError(f"need one current seed per vehicle ({n}), got {len(seeds)}")
        self.v_ned = self.mean_ned.copy()
        self._varying = bool(np.any(self.sigma > 0))
        if self._varying:
            self._normals = BlockNormals(generators(seeds, "current"), 2)
            # start from the stationary distribution
            self.v_ned[:, :2] += self.sigma[:, None] * self._normals()

    def step(self, dt: float) -> None:
        """Advance the Gauss–Markov deviation by dt [s] (exact discretisation)."""
        if not self._varying:
            return
        phi, base, kick = self.coefficients(dt)
        h = self.v_ned[:, :2]
        h *= phi
        h += base
        h += kick * self._normals()

    def coefficients(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(φ [N,1], (1 − φ) mean [N,2] m/s, kick σ√(1−φ²) [N,1] m/s) of one step of dt [s]:
        v ← φ v + (1 − φ) mean + kick z (horizontal NED components, z standard normal)."""
        if dt != getattr(self, "_dt", None):
            self._dt = dt
            self._phi = np.exp(-dt / self.tau)[:, None]
            self._kick = (self.sigma * np.sqrt(1 - np.exp(-2 * dt / self.tau)))[:, None]
            self._base = (1 - self._phi) * self.mean_ned[:, :2]
        return self._phi, self._base, self._kick

    @property
    def varying(self) -> bool:
        """Whether the current fluctuates (some σ > 0); a constant current needs no step."""
        return self._varying

    @property
    def normals(self):
        """The per-vehicle standard normal stream of the fluctuation (rng.BlockNormals), or None."""
        return self._normals if self._varying else None
