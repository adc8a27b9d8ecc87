"""ROS 2 nodes: thin wrappers that convert messages, hold parameters and call the core.

May import the core, ``config``, ``bags`` and ``usv_msgs_py``; never ``apps``.
"""
