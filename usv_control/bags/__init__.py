"""Bags: rosbag2/MCAP writing, recovery and scanning, info, run logs from bags, export, replay.

rclpy only in ``replay``.

Its place in the layering: docs/architecture.md (checked by test/test_layering.py).
"""
