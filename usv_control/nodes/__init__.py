"""ROS 2 nodes: thin wrappers that convert messages, hold parameters and call the core.

Its place in the layering: docs/architecture.md (checked by test/test_layering.py).
"""
