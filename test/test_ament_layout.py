"""The ament layout a full ROS install expects: colcon build, ``ros2 run`` lookup, launch file.

``colcon build`` (colcon and ament_package from PyPI) must install every node executable as
``lib/usv_control/<exe>`` with the ament index marker; the node is then started the way
``ros2 run usv_control <exe>`` does it, through ``get_package_prefix``.
"""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from rostest import REPO, node_command, probe, processes, ros_env

EXECUTABLES = ("usv_simulator", "usv_controller", "usv_trajectory", "usv_recorder",
               "usv_observer", "usv_allocator", "usv_excite", "usv_foxglove")
#: Started on their own, not by the stack's launch file (the identification manoeuvre).
NOT_LAUNCHED = {"usv_excite"}
SOURCES = ("usv_control", "usv_sim", "usv_msgs_py", "config", "launch", "layouts", "resource",
           "package.xml", "setup.py", "setup.cfg")


def _console_scripts() -> Iterator[str]:
    tree = ast.parse((REPO / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and " = " in node.value:
            yield node.value.split(" = ")[0]


@pytest.fixture(scope="module")
def colcon_install(tmp_path_factory) -> Path:
    colcon = Path(sys.executable).with_name("colcon")
    if not colcon.exists():
        pytest.fail("colcon is not installed in this environment (requirements/lock.txt)")
    ws = tmp_path_factory.mktemp("ws")
    src = ws / "src" / "usv_control"
    src.mkdir(parents=True)
    for name in SOURCES:
        path = REPO / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(path, src / name)
    env = {**os.environ, "COLCON_HOME": str(ws / ".colcon"), "COLCON_LOG_PATH": str(ws / "log")}
    proc = subprocess.run([str(colcon), "build", "--base-paths", "src", "--build-base", "build",
                           "--install-base", "install", "--event-handlers", "console_direct-"],
                          cwd=ws, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return ws / "install"


def test_colcon_installs_every_executable_and_the_index(colcon_install: Path) -> None:
    prefix = colcon_install / "usv_control"
    for exe in EXECUTABLES:
        path = prefix / "lib" / "usv_control" / exe
        assert path.is_file() and os.access(path, os.X_OK), path
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages" /
            "usv_control").is_file()
    assert (prefix / "share" / "usv_control" / "package.xml").is_file()
    assert (prefix / "share" / "usv_control" / "config" / "scenarios" / "paper.yaml").is_file()
    assert (prefix / "share" / "usv_control" / "config" / "cybership_suite.yaml").is_file()
    assert (prefix / "share" / "usv_control" / "config" / "vessels" /
            "shoebox_24kg.yaml").is_file()
    assert (prefix / "share" / "usv_control" / "launch" / "usv_stack.launch.py").is_file()
    for layout in ("usv_control.foxglove.json", "usv_control.plotjuggler.xml"):
        assert (prefix / "share" / "usv_control" / "layouts" / layout).is_file()


def test_node_starts_through_get_package_prefix(colcon_install: Path, tmp_path: Path) -> None:
    from nav_msgs.msg import Path as PathMsg

    from usv_msgs_py.qos import PATH_QOS

    env = ros_env(30, tmp_path)
    env["AMENT_PREFIX_PATH"] = str(colcon_install / "usv_control")
    lookup = subprocess.run(
        [sys.executable, "-c", "from ament_index_python.packages import get_package_prefix;"
         "print(get_package_prefix('usv_control'))"],
        env=env, capture_output=True, text=True, timeout=60, check=True)
    prefix = Path(lookup.stdout.strip())
    assert prefix == colcon_install / "usv_control"
    exe = prefix / "lib" / "usv_control" / "usv_trajectory"  # what `ros2 run` executes
    cmd = [str(exe)] + node_command("x", "-p", "shape:=line")[3:]
    with processes(env, tmp_path) as start, probe(env) as p:
        node = start("trajectory", cmd)
        paths = p.record(PathMsg, "reference_path", PATH_QOS)
        p.spin_until(lambda: len(paths) > 0, 30, "the installed node's path", [node])
    assert len(paths[0].poses) > 100 and paths[0].header.frame_id == "odom"


def test_launch_file_names_installed_executables() -> None:
    text = (REPO / "launch" / "usv_stack.launch.py").read_text()
    tree = ast.parse(text)
    executables = {kw.value.value for node in ast.walk(tree) if isinstance(node, ast.Call)
                   for kw in node.keywords if kw.arg == "executable"}
    assert executables == set(EXECUTABLES) - NOT_LAUNCHED
    assert executables <= set(_console_scripts())
    assert "generate_launch_description" in {n.name for n in tree.body
                                             if isinstance(n, ast.FunctionDef)}
