"""ROS 2 nodes: thin wrappers that convert messages, hold parameters and call the core."""
