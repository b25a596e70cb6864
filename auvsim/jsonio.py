"""Strict JSON for every result file: NaN and infinity become null, numpy scalars and arrays
become numbers and lists, and the output never holds the non-standard tokens NaN/Infinity."""

from __future__ import annotations

import json
import math

import numpy as np


def clean(x):
    """A copy of x with non-finite floats replaced by None and numpy types converted."""
    if isinstance(x, dict):
        return {str(k) if not isinstance(k, str) else k: clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return clean(x.tolist())
    if isinstance(x, np.generic):
        return clean(x.item())
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def dumps(obj, **kw) -> str:
    """json.dumps of clean(obj), refusing anything that is not strict JSON."""
    return json.dumps(clean(obj), allow_nan=False, **kw)
