"""Bags: rosbag2/MCAP writing, recovery and scanning, info, run logs from bags, export, replay.

Imports the core, ``config`` and ``usv_msgs_py``; rclpy only in ``replay``; never nodes or apps.
"""
