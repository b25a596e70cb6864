"""What the passive callback's fixed-address table buys: a fresh process's start-up with and without it.

    python benchmarks/callback_startup.py [--repeats 3]

Each sample is a fresh Python process that imports auvsim, builds a World of 20 vehicles and
steps it once with the compiled passive-force callback, timed from before the import to after the
step. "fixed": the table at passive_callback.FIXED_TABLE_ADDRESS, so the callback comes from numba's
disk cache; "elsewhere": the process first maps a page at that address itself, so the table lands
elsewhere and the callback is compiled in the process (what every process does where the address
cannot be had). Prints the medians and, last, a JSON line.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

# the page is taken before any auvsim import: importing passive_callback maps the table
CHILD = r"""
import ctypes, sys, time
t0 = time.perf_counter()
if sys.argv[1] == "elsewhere":
    libc = ctypes.CDLL(None)
    libc.mmap.restype = ctypes.c_void_p
    libc.mmap.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_long]
    addr = int(sys.argv[2])
    got = libc.mmap(addr, 4096, 0x1 | 0x2, 0x02 | 0x20 | 0x100000, -1, 0)
    assert got == addr, "could not take the table's page"
from auvsim.dynamics import passive_callback
from auvsim.dynamics.world import World
w = World("snapir_a18d", n=20)
w.step()
print(passive_callback.CACHED, time.perf_counter() - t0)
"""


def sample(mode: str, address: int) -> tuple[bool, float]:
    env = dict(os.environ)
    env.pop("NUMBA_DISABLE_JIT", None)
    out = subprocess.run(
        [sys.executable, "-c", CHILD, mode, str(address)], env=env, capture_output=True, text=True, timeout=600
    )
    if out.returncode != 0:
        raise SystemExit(out.stderr)
    cached, seconds = out.stdout.split()[-2:]
    return cached == "True", float(seconds)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    from auvsim.dynamics.passive_callback import FIXED_TABLE_ADDRESS

    sample("fixed", FIXED_TABLE_ADDRESS)  # warm-up: every cache filled
    result = {}
    for mode in ("fixed", "elsewhere"):
        runs = [sample(mode, FIXED_TABLE_ADDRESS) for _ in range(args.repeats)]
        result[mode] = {"cached": runs[0][0], "median_s": round(statistics.median(s for _, s in runs), 3)}
        print(f"{mode:9s}: callback cached on disk {runs[0][0]}, start-up to the first step "
              f"{result[mode]['median_s']:.3f} s (median of {args.repeats})")  # fmt: skip
    result["saved_s"] = round(result["elsewhere"]["median_s"] - result["fixed"]["median_s"], 3)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
