"""The acceleration labels: their names in a dataset and how they are computed from navigation truth.

Two labels, both body FRD in m/s²:
  vdot_b       = d/dt (C_nbᵀ v_NED)        the rate of the body-frame velocity the DVL measures
  a_inertial_b = C_nbᵀ · d/dt (v_NED)       the inertial acceleration resolved in the body frame
A simulator stores them exactly (from the dynamics); a sea recording has only a
sampled navigation solution, from which `differentiated_labels` differentiates
them (second-order central differences on the actual stamps, numpy.gradient,
one-sided at the two ends). `central_difference_labels` applies the same rule
to synthetic truth, so that synthetic and sea labels are alike.
"""

from __future__ import annotations

import numpy as np

from auvsim import frames

#: label name -> dataset field (in the dvl and truth groups)
LABELS = {"vdot_b": "vdot_b_mps2", "a_inertial_b": "a_inertial_b_mps2"}
#: where training takes labels from: the file's stored fields or differentiated truth; one default everywhere
LABEL_SOURCES = ("central_difference", "stored")
DEFAULT_LABEL_SOURCE = "central_difference"


def differentiated_labels(t_s, C_nb, v_ned_mps):
    """(vdot_b, a_inertial_b) [K, 3] in m/s², body FRD, by central differences on the stamps t_s [K] (s)
    of v_b = C_nbᵀ v_NED and of v_NED; C_nb [K, 3, 3] body FRD -> NED, v_ned_mps [K, 3]."""
    vdot_b = np.gradient(frames.apply_T(C_nb, v_ned_mps), t_s, axis=0)
    a_inertial_b = frames.apply_T(C_nb, np.gradient(v_ned_mps, t_s, axis=0))
    return vdot_b, a_inertial_b


def central_difference_labels(truth: dict, label: str, t_dvl: np.ndarray, where: str = "trajectory") -> np.ndarray:
    """Labels [K, 3] (m/s², body FRD) differentiated as a navigation solution would be, from a truth
    group ({"time_s", "q_nb", "v_b_mps"}) sampled at the DVL stamps t_dvl (s). On synthetic data this
    replaces the instantaneous accelerations by the central-difference average the sea labels are."""
    if label not in LABELS:
        raise ValueError(f"label must be one of {sorted(LABELS)}, got {label!r}")
    t = truth["time_s"]
    idx = np.clip(np.searchsorted(t, t_dvl), 1, len(t) - 1)
    idx = np.where(np.abs(t[idx - 1] - t_dvl) < np.abs(t[idx] - t_dvl), idx - 1, idx)
    if np.abs(t[idx] - t_dvl).max() > 1e-6:
        raise ValueError(f"{where}: the truth has no samples at the DVL stamps (needed for central-difference labels)")
    C = frames.quat_to_rotmat(truth["q_nb"][idx])
    vdot_b, a_inertial_b = differentiated_labels(t_dvl, C, frames.apply(C, truth["v_b_mps"][idx]))
    return vdot_b if label == "vdot_b" else a_inertial_b
