"""Plans checked against the machine's memory before anything runs: the estimate, what is available, and
the option that makes the plan smaller, in one message.

Estimates (bytes) come from measurements in docs/benchmarks.md: one 64-vehicle x 400 s batch at
100 Hz truth peaks at 1,809 MiB (the whole process), about 740 bytes per vehicle and truth sample.
"""

from __future__ import annotations

import os

#: peak resident memory per vehicle and truth sample of a simulated batch (docs/benchmarks.md)
BYTES_PER_VEHICLE_SAMPLE = 740
#: the fraction of the available memory a plan may take
USABLE_FRACTION = 0.9


class MemoryPlanError(ValueError):
    """A plan that does not fit the available memory; the message gives both numbers and the fix."""


def available_bytes() -> int | None:
    """Memory available to new allocations now (Linux MemAvailable), or None where it cannot be read."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def simulation_bytes(vehicles: int, duration_s: float, truth_rate_hz: float) -> int:
    """Peak memory [bytes] of simulating `vehicles` together for duration_s with truth at truth_rate_hz."""
    return int(vehicles * (duration_s * truth_rate_hz + 1) * BYTES_PER_VEHICLE_SAMPLE)


def check(need: int, what: str, fix: str) -> None:
    """Refuse a plan needing `need` bytes when more than USABLE_FRACTION of the available memory."""
    have = available_bytes()
    if have is not None and need > USABLE_FRACTION * have:
        raise MemoryPlanError(
            f"{what} needs about {need / 1e9:.1f} GB of memory, but {have / 1e9:.1f} GB is available; {fix}"
        )
