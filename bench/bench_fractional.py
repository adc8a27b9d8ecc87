"""Benchmark of the streaming fractional operators; prints one JSON document on stdout.

For orders 0.7 and -0.7 and each history length (default 60 s, 600 s and 1 h at 1 kHz), a
FULL-memory and a BOUNDED operator on (3,) samples are pre-filled with that much history (with
the bulk-loading helper ``_prefill``, equivalent to streaming), then ``calls`` single ``update``
calls are timed one by one with ``time.perf_counter_ns`` (garbage collector off). Reported per
case: median, p99 and max in microseconds, and ``memory_bytes``. Whole run: about a minute,
dominated by the full-memory operator at 1 h (one 3.6e6-row dot product per call).

Run: ``.venv/bin/python bench/bench_fractional.py [--quick]``.
"""

from __future__ import annotations

import argparse
import gc
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from usv_control.control.fractional import (  # noqa: E402
    BoundedGrunwaldLetnikov,
    GrunwaldLetnikov,
    Initialisation,
)


def _time_updates(op, samples: np.ndarray) -> dict[str, float]:
    """Time one ``update`` per row of ``samples``; return median/p99/max in microseconds."""
    clock = time.perf_counter_ns
    out = np.empty(len(samples))
    update = op.update
    enabled = gc.isenabled()
    gc.disable()
    try:
        for i, x in enumerate(samples):
            start = clock()
            update(x)
            out[i] = clock() - start
    finally:
        if enabled:
            gc.enable()
    us = out * 1e-3
    return {"median_us": round(float(np.median(us)), 2),
            "p99_us": round(float(np.percentile(us, 99)), 2),
            "max_us": round(float(us.max()), 2)}


def bench_operators(histories_s: tuple[float, ...] = (60, 600, 3600), dt: float = 1e-3,
                    orders: tuple[float, ...] = (0.7, -0.7), calls: int = 2000,
                    initialisation: Initialisation = Initialisation.RL,
                    seed: int = 0) -> dict:
    """Per-call cost and memory of FULL and BOUNDED operators against history length.

    Args:
        histories_s: History lengths in seconds loaded before timing.
        dt: Sample period in seconds.
        orders: Operator orders to benchmark.
        calls: Number of timed single ``update`` calls per case (>= 2000 recommended).
        initialisation: Initialisation of the operators.
        seed: Seed of the random-walk test signal.

    Returns:
        ``{"dt": ..., "calls": ..., "machine": {...}, "results": [row, ...]}`` with one row per
        (order, memory, history): ``order``, ``memory`` ("full" or "bounded"), ``history_s``,
        ``median_us``, ``p99_us``, ``max_us``, ``memory_bytes``; bounded rows also give
        ``n_nodes``.
    """
    rng = np.random.default_rng(seed)
    longest = int(round(max(histories_s) / dt))
    history = np.cumsum(rng.normal(scale=1e-2, size=(longest, 3)), axis=0)
    warmup = 50
    timed = history[-1] + np.cumsum(rng.normal(scale=1e-2, size=(calls + warmup, 3)), axis=0)
    results = []
    for order in orders:
        for seconds in histories_s:
            steps = int(round(seconds / dt))
            for memory in ("full", "bounded"):
                if memory == "full":
                    op = GrunwaldLetnikov(order, dt, None, initialisation)
                else:
                    op = BoundedGrunwaldLetnikov(order, dt, initialisation)
                op._prefill(history[longest - steps:])
                for x in timed[:warmup]:  # warm-up (caches, first-call paths)
                    op.update(x)
                row = {"order": order, "memory": memory, "history_s": seconds,
                       **_time_updates(op, timed[warmup:]), "memory_bytes": op.memory_bytes}
                if memory == "bounded":
                    row["n_nodes"] = op.n_nodes
                results.append(row)
                del op
                gc.collect()
    return {
        "dt": dt,
        "calls": calls,
        "initialisation": Initialisation(initialisation).value,
        "machine": {"python": platform.python_version(), "numpy": np.__version__,
                    "processor": platform.processor() or platform.machine()},
        "results": results,
    }


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="60 s history only (smoke test)")
    args = parser.parse_args()
    hist = (60,) if args.quick else (60, 600, 3600)
    print(json.dumps(bench_operators(histories_s=hist), indent=2))
