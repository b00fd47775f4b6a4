"""Warm timing and result files shared by the benchmark scripts (run them from any folder: each
adds its own)."""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Callable

import numpy as np

from uavland.atomic import atomic_write


def best_mean_ms(fn: Callable[[], object], repeat: int) -> tuple[float, float]:
    """(best, mean) wall time of ``fn()`` in ms over ``repeat`` calls, after one untimed call
    (numba compilation and caches warm)."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times) * 1e3, float(np.mean(times)) * 1e3


def save_json(path, data, indent: int = 2) -> None:
    """Write ``data`` as JSON to ``path`` atomically (temp file, then rename: uavland.atomic)."""
    text = json.dumps(data, indent=indent) + "\n"
    atomic_write(path, lambda fh: fh.write(text), binary=False)


def machine_header() -> dict:
    """What a result file says of the machine it was measured on, load average at the start."""
    return {
        "machine": platform.machine(),
        "cpu_count": os.cpu_count(),
        "load_average_start": os.getloadavg(),
    }
