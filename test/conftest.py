"""Session-wide safety net: nothing in the test process discovers beyond this machine.

Each DDS test still picks its own ``ROS_DOMAIN_ID`` (see ``rostest.ros_env``); nodes started in
the test process itself (probes, fixtures) read the discovery range from this environment.
"""

import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_STATIC_PEERS", None)
