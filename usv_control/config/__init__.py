"""Typed schema of the parameter files in ``config/``: node configurations and scenario files.

Pure (no rclpy); imports only ``params``, ``control`` and ``usv_sim``. Nodes and apps read
their settings through it.
"""
