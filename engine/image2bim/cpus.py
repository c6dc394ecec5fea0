"""How many CPU cores this process may use (the stages size their worker pools by it)."""

from __future__ import annotations

import os


def cores() -> int:
    """CPU cores this process may use: its affinity mask where the OS has one (a container or
    ``taskset`` limits it below ``os.cpu_count()``), else every core."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)
