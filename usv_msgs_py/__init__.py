"""usv_msgs_py."""
