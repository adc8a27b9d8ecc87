"""What the live view costs the control loop: lockstep step rate with and without ``usv_foxglove``.

The lab vessel (controller, allocator, actuators, recorder) runs in lockstep through ``usv
bringup``, so its rate is the machine's: each simulated step waits for the whole loop. Runs
alternate without the live view (A), with ``--foxglove`` and a client of the Foxglove protocol
(``test/foxglove_client.py``) subscribed to the topics the shipped layouts show (B), and to
every channel (C), so all three see the same machine load (a server nobody watches subscribes
to nothing and costs less still). The rate is the simulator's own ``steps/s``
(steps over the wall time since its first state, from its final log line).

Target (the server costs the control loop less than 5 % of its step rate): the median
rate of B at least 0.95 x that of A; C is reported beside it. Printed as one JSON document
with the absolutes beside the ratios. Run: ``.venv/bin/python bench/bench_foxglove.py
[--quick]`` (domain 77, localhost only).
"""

from __future__ import annotations

import json
import re
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "test"))
from foxglove_client import FoxgloveClient  # noqa: E402
from rostest import ros_env  # noqa: E402

from usv_control.viz.layouts import referenced_fields  # noqa: E402

SCENARIO = REPO / "config" / "scenarios" / "lab_vessel.yaml"
DOMAIN = 77
#: The topics the shipped layouts show (what a user watching them subscribes to).
LAYOUT_TOPICS = {t for t, _, _ in referenced_fields()}
RATE = re.compile(r"simulation ended at t = .*?, ([0-9.]+) steps/s")


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _watch(port: int, stop: threading.Event, only: set[str] | None) -> dict[str, int]:
    """Subscribe to the channels of ``only`` (None: every one) until ``stop``; counts."""
    from websockets.exceptions import ConnectionClosed

    client = FoxgloveClient(f"ws://127.0.0.1:{port}", timeout_s=60)
    topics: set[str] = set()
    try:
        while not stop.is_set():
            new = {c["topic"] for c in client.got.channels.values()
                   if only is None or c["topic"] in only} - topics
            if new:
                topics |= new
                client.want(*new)
            client.pump(0.1)
    except ConnectionClosed:
        pass  # the run ended and the server with it
    client.close()
    return {t: len(m) for t, m in client.got.messages.items()}


def run(duration_s: float, foxglove: bool, work: Path, only: set[str] | None = None) -> dict:
    """One lockstep run; its step rate and (with the live view) what the client got."""
    port = _port()
    cmd = [sys.executable, "-m", "usv_control.apps.cli", "bringup", str(SCENARIO), "--mode",
           "lockstep", "--duration", str(duration_s), "--record", str(work / "bag"),
           "--log-dir", str(work / "logs"), "--quiet"]
    if foxglove:
        cmd += ["--foxglove", str(port)]
    stop, got = threading.Event(), {}
    proc = subprocess.Popen(cmd, cwd=REPO, env=ros_env(DOMAIN, work))
    watcher = None
    if foxglove:
        watcher = threading.Thread(target=lambda: got.update(_watch(port, stop, only)), daemon=True)
        watcher.start()
    try:
        code = proc.wait(timeout=60 + 30 * duration_s)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=60)
        stop.set()
        if watcher is not None:
            watcher.join(timeout=30)
    m = RATE.search((work / "logs" / "usv_simulator.log").read_text())
    return {"exit_code": code, "steps_per_s": float(m.group(1)) if m else None,
            "received": sum(got.values()) if foxglove else None}


def main() -> int:
    quick = "--quick" in sys.argv
    duration, pairs = (10.0, 2) if quick else (30.0, 4)
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_foxglove_") as tmp:
        for i in range(pairs):
            for label, fox, only in (("A", False, None), ("B", True, LAYOUT_TOPICS),
                                     ("C", True, None)):
                work = Path(tmp) / f"{i}{label}"
                work.mkdir()
                r = run(duration, fox, work, only) | {"condition": label, "pair": i}
                print(json.dumps(r), file=sys.stderr, flush=True)
                rows.append(r)

    def median(label: str) -> float | None:
        rates = [r["steps_per_s"] for r in rows if r["condition"] == label and r["steps_per_s"]]
        return statistics.median(rates) if rates else None

    a, b, c = median("A"), median("B"), median("C")
    ratio_b = b / a if a and b else None
    print(json.dumps({
        "benchmark": "foxglove live view vs lockstep step rate", "scenario": SCENARIO.name,
        "duration_s": duration, "pairs": pairs,
        "conditions": {"A": "no live view", "B": "live view, a client on the layout's topics",
                       "C": "live view, a client on every channel"},
        "median_steps_per_s": {"A": a, "B": b, "C": c},
        "ratio_B_over_A": ratio_b, "ratio_C_over_A": c / a if a and c else None,
        "target_ratio_B": 0.95, "met": ratio_b is not None and ratio_b >= 0.95,
        "runs": rows}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
