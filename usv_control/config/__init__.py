"""Typed schema of the parameter files in ``config/``: node configurations and scenario files.

Pure (no rclpy). Nodes and apps read their settings through it.

Its place in the layering: docs/architecture.md (checked by test/test_layering.py).
"""
