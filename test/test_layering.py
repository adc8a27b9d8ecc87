"""The package layering, read from the source: every import (also inside functions) is checked.

Layers of ``usv_control``, lowest first; a module may import its own layer and those below it,
plus ``usv_sim`` and, from ``bags`` up, ``usv_msgs_py`` (see ``usv_control/__init__.py`` and
``docs/architecture.md``). The pure core (``params``, ``control``, ``estimation``, ``analysis``,
``config``) and ``usv_sim`` import no ROS at all; ``usv_sim`` and ``usv_msgs_py`` never import
``usv_control``.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("usv_control", "usv_sim", "usv_msgs_py")
LAYERS = ("params", "control", "estimation", "analysis", "config", "studies", "bags", "viz",
          "nodes",
          "apps")
CORE = {"params", "control", "estimation", "analysis", "config", "studies"}
#: Top-level modules that belong to ROS (client library, message packages, bag-type support).
ROS_ROOTS = ("rclpy", "rosidl_runtime_py", "rosidl_parser", "rcl_interfaces", "builtin_interfaces",
             "lifecycle_msgs", "rosgraph_msgs")
#: Bag libraries: only the ``bags`` layer (and nodes that record) use them.
BAG_ROOTS = ("rosbags", "mcap", "mcap_ros2")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules() -> dict[str, Path]:
    found = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            found[module_name(path)] = path
    return found


def imports_of(name: str, path: Path) -> set[str]:
    """Absolute names of every module ``path`` imports, anywhere in the file."""
    is_pkg = path.name == "__init__.py"
    base = name.split(".") if is_pkg else name.split(".")[:-1]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                anchor = base[: len(base) - node.level + 1]
                mod = ".".join(anchor + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.add(mod)
            out.update(f"{mod}.{alias.name}" for alias in node.names)
    return out


def layer(module: str) -> str | None:
    """Layer of a ``usv_control`` module (``None`` for the package itself)."""
    parts = module.split(".")
    if parts[0] != "usv_control" or len(parts) < 2:
        return None
    return parts[1] if parts[1] in LAYERS else f"<unknown {parts[1]}>"


def is_ros(module: str) -> bool:
    root = module.split(".")[0]
    return root in ROS_ROOTS or root.endswith("_msgs") or root.endswith("_srvs")


def violations(name: str, imported: set[str]) -> list[str]:
    """Every rule ``name`` breaks by importing ``imported``."""
    found = []
    top = name.split(".")[0]
    own = layer(name)
    for mod in sorted(imported):
        root = mod.split(".")[0]
        if top in ("usv_sim", "usv_msgs_py") and root == "usv_control":
            found.append(f"{name} imports {mod}: {top} never imports usv_control")
        if top == "usv_sim" and (root == "usv_msgs_py" or is_ros(mod)):
            found.append(f"{name} imports {mod}: usv_sim is pure numpy")
        if own in CORE and (is_ros(mod) or root in BAG_ROOTS or root == "usv_msgs_py"):
            found.append(f"{name} imports {mod}: the core ({own}) imports no ROS, no bags "
                         "and no message conversions")
        if own == "bags" and root == "rclpy" and name != "usv_control.bags.replay":
            found.append(f"{name} imports {mod}: in bags only the replay talks to ROS")
        theirs = layer(mod)
        if own is not None and theirs is not None and theirs in LAYERS and own in LAYERS \
                and LAYERS.index(theirs) > LAYERS.index(own):
            found.append(f"{name} ({own}) imports {mod} ({theirs}): a lower layer imports a "
                         "higher one")
        if own is not None and own not in LAYERS:
            found.append(f"{name}: {own} is no layer; add it to docs/architecture.md and here")
    return found


def test_every_module_is_in_a_layer_and_imports_downwards():
    found = modules()
    assert len(found) > 30  # the walk really sees the tree
    problems = [p for name, path in found.items() for p in violations(name, imports_of(name, path))]
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("name, imported, rule", [
    ("usv_control.control.rbf", {"usv_control.nodes.common"}, "higher one"),
    ("usv_control.analysis.metrics", {"rclpy.node"}, "no ROS"),
    ("usv_control.config.nodes", {"geometry_msgs.msg"}, "no ROS"),
    ("usv_control.control.fractional", {"rosbags.highlevel"}, "no bags"),
    ("usv_control.analysis.plots", {"usv_msgs_py.frames"}, "no message conversions"),
    ("usv_control.nodes.controller", {"usv_control.apps.demo"}, "higher one"),
    ("usv_control.bags.info", {"rclpy"}, "only the replay"),
    ("usv_sim.cybership2", {"usv_control.params"}, "never imports usv_control"),
    ("usv_msgs_py.frames", {"usv_control.control.trajectories"}, "never imports usv_control"),
])
def test_the_rules_catch_a_wrong_import(name, imported, rule):
    assert any(rule in p for p in violations(name, imported))


def test_relative_imports_are_resolved(tmp_path, monkeypatch):
    pkg = tmp_path / "usv_control" / "control"
    pkg.mkdir(parents=True)
    (pkg / "x.py").write_text("from ..nodes import common\nfrom . import rbf\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    got = imports_of("usv_control.control.x", pkg / "x.py")
    assert {"usv_control.nodes.common", "usv_control.control.rbf"} <= got


def test_core_imports_with_ros_blocked():
    """The static rule holds at run time: each core module imports with ROS made unimportable."""
    core = [name for name in modules()
            if name.split(".")[0] == "usv_sim" or layer(name) in CORE]
    blocked = ROS_ROOTS + BAG_ROOTS + ("nav_msgs", "geometry_msgs", "std_msgs", "diagnostic_msgs")
    code = ("import importlib, sys\n"
            f"for m in {blocked!r}:\n    sys.modules[m] = None\n"
            f"for m in {core!r}:\n    importlib.import_module(m)\n"
            "print(len(sys.modules))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every module import cycle of ``graph`` (module -> modules it imports), each once."""
    found: list[list[str]] = []
    state: dict[str, int] = {}  # 1: on the current path, 2: done

    def visit(v: str, path: list[str]) -> None:
        state[v] = 1
        for w in sorted(graph.get(v, ())):
            if state.get(w) == 1:
                cycle = path[path.index(w):]
                if not any(set(cycle) == set(c) for c in found):
                    found.append(cycle)
            elif w not in state:
                visit(w, path + [w])
        state[v] = 2

    for v in sorted(graph):
        if v not in state:
            visit(v, [v])
    return found


def test_no_module_import_cycles():
    """Also inside one layer (e.g. two analysis modules importing each other, even from inside
    functions): each concept sits below the ones that use it."""
    mods = modules()
    graph = {name: {m for m in imports_of(name, path) if m in mods and m != name}
             for name, path in mods.items()}
    cycles = import_cycles(graph)
    assert not cycles, "\n".join(" -> ".join(c + [c[0]]) for c in cycles)


def test_the_cycle_finder_by_hand():
    assert import_cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert import_cycles({"a": {"b"}, "b": set()}) == []
    assert len(import_cycles({"a": {"b"}, "b": {"a"}, "c": {"d"}, "d": {"c"}})) == 2
