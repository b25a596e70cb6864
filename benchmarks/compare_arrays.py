"""How far the arrays of two dataset files apart are (not a test): a format change measured.

    python benchmarks/compare_arrays.py OLD.h5 NEW.h5

For every array of every trajectory group present in both files: the time stamps (time_s,
measured_at_s) by their largest difference [s], every other array by whether its values are equal
(NaN equal to NaN) and, where they differ, by its largest difference against the array's largest
magnitude (both in its unit; NaN where only one of the two is NaN, counted apart). Prints these, the
arrays that differ most by field (over the trajectories), how far each trajectory's positions are
apart (the largest distance [m] and when it first exceeds 1e-9 m, 1 mm and 1 m) and, last, a JSON
line.
"""

from __future__ import annotations

import argparse
import json

import h5py
import numpy as np

TIME_FIELDS = ("time_s", "measured_at_s")


def compare(old: str, new: str) -> dict:
    worst, differ, compared, largest, parted = 0.0, [], 0, {}, {}
    with h5py.File(old, "r") as a, h5py.File(new, "r") as b:
        for tid in sorted(set(a["trajectories"]) & set(b["trajectories"])):
            for group in a[f"trajectories/{tid}"]:
                ga, gb = a[f"trajectories/{tid}/{group}"], b[f"trajectories/{tid}"].get(group)
                if not isinstance(ga, h5py.Group) or gb is None:
                    continue
                for name in sorted(set(ga) & set(gb)):
                    x, y = ga[name][()], gb[name][()]
                    compared += 1
                    if name in TIME_FIELDS:
                        worst = max(worst, float(np.nanmax(np.abs(x - y))) if x.size else 0.0)
                    elif not np.array_equal(x, y, equal_nan=x.dtype.kind == "f"):
                        differ.append(f"{tid}/{group}/{name}")
                        if x.dtype.kind in "fiu" and x.shape == y.shape:
                            xf, yf = x.astype(float), y.astype(float)
                            both = np.isfinite(xf) & np.isfinite(yf)
                            d = float(np.max(np.abs(xf - yf)[both])) if both.any() else 0.0
                            size = float(np.max(np.abs(xf[both]))) if both.any() else 0.0
                            lone = int(np.sum(np.isnan(xf) != np.isnan(yf)))
                            old = largest.get(f"{group}/{name}", (0.0, 0.0, 0))
                            largest[f"{group}/{name}"] = (max(old[0], d), max(old[1], size), old[2] + lone)
            pa, pb = (h5.get(f"trajectories/{tid}/truth/pos_ned_m") for h5 in (a, b))
            if pa is not None and pb is not None and pa.shape == pb.shape:  # where the two tracks part
                apart = np.linalg.norm(pa[()] - pb[()], axis=-1)
                t = a[f"trajectories/{tid}/truth/time_s"][()]
                first = {
                    f"first_above_{lim:g}_m_at_s": (float(t[np.argmax(apart > lim)]) if (apart > lim).any() else None)
                    for lim in (1e-9, 1e-3, 1.0)
                }
                parted[tid] = {"largest_m": float(apart.max()), **first}
    return {
        "arrays_compared": compared,
        "positions_apart": parted,
        "max_time_stamp_difference_s": worst,
        "other_arrays_differing": differ,
        "largest_difference_by_field": {
            k: {"difference": v[0], "magnitude": v[1], "nan_in_one": v[2]} for k, v in largest.items()
        },
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    args = ap.parse_args()
    r = compare(args.old, args.new)
    print(f"time stamps: at most {r['max_time_stamp_difference_s']:.3g} s apart")
    print(f"other arrays differing: {len(r['other_arrays_differing'])} of {r['arrays_compared']}")
    for field, v in sorted(
        r["largest_difference_by_field"].items(), key=lambda kv: -kv[1]["difference"] / max(kv[1]["magnitude"], 1e-300)
    ):
        nan = f", NaN in one file only: {v['nan_in_one']}" if v["nan_in_one"] else ""
        print(f"  {field:40s} largest difference {v['difference']:.3g} of magnitude {v['magnitude']:.3g}{nan}")
    for tid, p in r["positions_apart"].items():
        marks = ", ".join(
            f"> {k.split('_')[2]} m from {v:g} s" for k, v in p.items() if k.startswith("first") and v is not None
        )
        print(
            f"  trajectory {tid}: positions (truth/pos_ned_m) up to {p['largest_m']:.2g} m apart{'; ' + marks if marks else ''}"
        )
    print(json.dumps(r))


if __name__ == "__main__":
    main()
