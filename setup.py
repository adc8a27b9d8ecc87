"""ament_python / pip packaging for the usv_control ROS 2 package.

The PyPI ROS wheels are an extra (``.[ros-wheels]``) so that a robot with an apt ROS Jazzy
install (where rclpy and the messages come from the system) is not shadowed by them.
"""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "usv_control"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=["usv_control", "usv_control.*", "usv_sim", "usv_sim.*",
                                    "usv_msgs_py", "usv_msgs_py.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/config/scenarios", glob("config/scenarios/*.yaml")),
        (f"share/{PACKAGE}/config/vessels", glob("config/vessels/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/layouts", glob("layouts/*")),
    ],
    python_requires=">=3.10",
    install_requires=[
        "numpy>=1.24",
        "scipy>=1.10",
        "daqp>=0.11",
        "casadi>=3.6",   # the time-optimal manoeuvre (usv_control.analysis.minimum_time)
        "optuna>=4.0",   # usv tune
        "matplotlib>=3.6",
        "PyYAML>=6.0",
        "rosbags>=0.11.9",
        "mcap>=1.1",
        "mcap-ros2-support>=0.5",
        "foxglove-sdk>=0.30",  # usv_foxglove, the live view; its layouts
    ],
    extras_require={
        "ros-wheels": [
            "ros-jazzy-rclpy==7.1.6",
            "ros-jazzy-common-interfaces==5.3.6",
            "ros-jazzy-rmw-fastrtps-cpp==8.4.3",
        ],
        # websockets: the test's own client of the live view
        "dev": ["pytest>=8", "ruff>=0.5", "websockets>=13"],
        "parquet": ["pyarrow>=14"],
        "study-dask": ["distributed>=2024.1"],  # usv study ... --scheduler tcp://HOST:PORT
    },
    zip_safe=True,
    maintainer="usv_control maintainers",
    maintainer_email="usv-control@example.org",
    description="RBF-FTFOSMC fixed-time trajectory tracking for USVs (ROS 2 Jazzy)",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "usv = usv_control.apps.cli:main",
            "usv_simulator = usv_control.nodes.simulator:main",
            "usv_controller = usv_control.nodes.controller:main",
            "usv_trajectory = usv_control.nodes.trajectory:main",
            "usv_recorder = usv_control.nodes.recorder:main",
            "usv_allocator = usv_control.nodes.allocator:main",
            "usv_observer = usv_control.nodes.observer:main",
            "usv_excite = usv_control.nodes.excite:main",
            "usv_foxglove = usv_control.nodes.foxglove:main",
        ],
    },
)
