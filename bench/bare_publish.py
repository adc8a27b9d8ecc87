"""The floor of ``bench_replay``: a bag's bytes published back to back, no schedule.

The same messages (bytes), publishers and QoS as ``usv bag replay`` (with ``--clock`` also a
``/clock`` before each), but no targets, no clock reads and no sleeps: what rclpy's publish
can do on this machine. Waits for one subscriber per topic first; prints one JSON line:
``messages`` (bag messages), ``seconds``, ``messages_per_s``. Discovery and domain from the
environment (``bench_replay.py`` sets both).

Run: ``bare_publish.py BAG [--clock]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main() -> int:
    """Publish the bag once as fast as possible and print the rate."""
    import rclpy
    from rclpy.qos import QoSProfile
    from rosgraph_msgs.msg import Clock

    from usv_control.bags.info import open_bag_file
    from usv_control.bags.replay import offered_profiles
    from usv_control.bags.scan import scan_mcap
    from usv_msgs_py.cdr_control import clock_cdr
    from usv_msgs_py.qos import CLOCK_QOS
    from usv_msgs_py.registry import message_class

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("bag")
    parser.add_argument("--clock", action="store_true")
    args = parser.parse_args()
    folder, mcap = open_bag_file(args.bag)
    messages = sorted(scan_mcap(mcap), key=lambda m: m.t_ns)
    rclpy.init()
    node = rclpy.create_node("bare_publish")
    qos = offered_profiles(folder)
    pubs = {m.topic: node.create_publisher(message_class(m.msgtype), m.topic,
                                           qos.get(m.topic, QoSProfile(depth=1000)))
            for m in messages}
    clock_pub = node.create_publisher(Clock, "/clock", CLOCK_QOS) if args.clock else None
    plan = [(pubs[m.topic].publish, m.data) for m in messages]
    clocks = [clock_cdr(m.t_ns) for m in messages] if args.clock else None
    deadline = time.monotonic() + 30.0
    while any(p.get_subscription_count() < 1 for p in pubs.values()):
        if time.monotonic() > deadline:
            raise SystemExit("bare_publish: no subscriber")
        time.sleep(0.01)
    start = time.perf_counter()
    if clocks is None:
        for publish, data in plan:
            publish(data)
    else:
        for (publish, data), c in zip(plan, clocks):
            clock_pub.publish(c)
            publish(data)
    seconds = time.perf_counter() - start
    for p in pubs.values():
        p.wait_for_all_acked(rclpy.duration.Duration(seconds=10.0))
    print(json.dumps({"messages": len(plan), "seconds": round(seconds, 6),
                      "messages_per_s": round(len(plan) / seconds, 1)}))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
