"""``package.xml`` names every ROS package the code and the launch file import, and the README's
robot pip line every Python library without a rosdep key, so ``rosdep install`` plus that line
leaves no node unable to start. Read from the source (every import, also inside functions)."""

from __future__ import annotations

import ast
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCES = [*(ROOT / pkg for pkg in ("usv_control", "usv_msgs_py", "usv_sim")), ROOT / "launch"]
#: Python libraries with a rosdep key, and the key.
ROSDEP_KEYS = {"numpy": "python3-numpy", "scipy": "python3-scipy", "yaml": "python3-yaml",
               "matplotlib": "python3-matplotlib"}
#: Python libraries without one: the README's pip line must name them (pip names).
PIP_ONLY = {"rosbags": "rosbags", "mcap": "mcap", "daqp": "daqp", "optuna": "optuna",
            "casadi": "casadi", "pyarrow": "pyarrow", "distributed": "distributed",
            "foxglove": "foxglove-sdk"}
OWN = {"usv_control", "usv_msgs_py", "usv_sim"}


def is_ros(name: str) -> bool:
    return (name in {"rclpy", "launch", "launch_ros", "ament_index_python"}
            or name.endswith(("_msgs", "_srvs", "_interfaces")))


def imported() -> set[str]:
    names: set[str] = set()
    for folder in SOURCES:
        for path in folder.rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                if isinstance(node, ast.Import):
                    names.update(a.name.split(".")[0] for a in node.names)
                elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                    names.add(node.module.split(".")[0])
    return names - OWN - set(sys.stdlib_module_names) - {"__future__"}


def exec_depends() -> set[str]:
    root = ET.parse(ROOT / "package.xml").getroot()
    return {e.text.strip() for e in root.iter("exec_depend")}


def test_every_import_is_a_dependency():
    names = imported()
    assert {"rclpy", "nav_msgs", "launch_ros", "sensor_msgs", "numpy"} <= names  # it sees them
    unknown = sorted(n for n in names if not is_ros(n) and n not in ROSDEP_KEYS
                     and n not in PIP_ONLY)
    assert not unknown, f"classify these imports here and declare them: {unknown}"
    deps = exec_depends()
    missing = sorted({n for n in names if is_ros(n)} - deps)
    assert not missing, f"package.xml lacks exec_depend: {missing}"
    keys = sorted(ROSDEP_KEYS[n] for n in names if n in ROSDEP_KEYS and ROSDEP_KEYS[n]
                  not in deps)
    assert not keys, f"package.xml lacks exec_depend: {keys}"


def test_the_readme_pip_line_names_every_library_without_a_key():
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Installing in either world"):text.index("## What is in here")]
    named = set(re.findall(r"[a-z0-9][a-z0-9-]+", " ".join(re.findall(r"`([^`]*)`", section))))
    missing = sorted(pip for mod, pip in PIP_ONLY.items() if mod in imported()
                     and pip not in named)
    assert not missing, f"README's install section does not name: {missing}"
