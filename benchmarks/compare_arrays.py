"""How far the arrays of two dataset files apart are (not a test): a format change measured.

    python benchmarks/compare_arrays.py OLD.h5 NEW.h5

For every array of every trajectory group present in both files: the time stamps (time_s,
measured_at_s) by their largest difference [s], every other array by whether its values are equal
(NaN equal to NaN). Prints the two and, last, a JSON line.
"""

from __future__ import annotations

import argparse
import json

import h5py
import numpy as np

TIME_FIELDS = ("time_s", "measured_at_s")


def compare(old: str, new: str) -> dict:
    worst, differ, compared = 0.0, [], 0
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
    return {"arrays_compared": compared, "max_time_stamp_difference_s": worst, "other_arrays_differing": differ}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    args = ap.parse_args()
    r = compare(args.old, args.new)
    print(f"time stamps: at most {r['max_time_stamp_difference_s']:.3g} s apart")
    print(f"other arrays differing: {len(r['other_arrays_differing'])} of {r['arrays_compared']}")
    print(json.dumps(r))


if __name__ == "__main__":
    main()
