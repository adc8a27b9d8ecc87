"""The layouts shipped in ``layouts/``: one Foxglove layout and one PlotJuggler layout.

Both show the same signals of one vessel's stack in the root namespace (:data:`PLOTS`): the
position and heading errors, the commanded and the applied wrench (their gap is the
actuators' saturation: the limits are parameters, not a topic), the sliding variable s, the
RBF estimate f̂ against the simulator's lumped uncertainty f_u, and the actuator commands; the
Foxglove one adds a 3D view in ``odom`` (vessel pose, hull outline, its trail, the reference
path) and the diagnostics. Time is each message's ``header.stamp`` (simulated time in a
lockstep run).

``python -m usv_control.viz.layouts`` (``make docs``) writes the files from this module;
``--check`` fails when the committed files differ. :func:`referenced_fields` lists every
(topic, field) a layout reads, which a test checks against a recorded bag, so a renamed topic
breaks the test, not the user's view.
"""

from __future__ import annotations

import argparse
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import foxglove.layouts as fl

from usv_sim.actuators import ACTUATOR_NAMES

__all__ = ["DIAGNOSTICS_TOPIC", "LAYOUT_DIR", "PLOTS", "SCENE_TOPICS", "Series",
           "foxglove_layout", "plotjuggler_layout", "referenced_fields", "main"]

#: Where the layouts live in the repository (installed to ``share/usv_control/layouts``).
LAYOUT_DIR = Path(__file__).resolve().parents[2] / "layouts"
FOXGLOVE_FILE = "usv_control.foxglove.json"
PLOTJUGGLER_FILE = "usv_control.plotjuggler.xml"


@dataclass(frozen=True)
class Series:
    """One plotted signal.

    Attributes:
        topic: Absolute topic name.
        field: Dotted field path in the message (``vector.x``), or an array field of a
            ``sensor_msgs/JointState`` (``velocity``) with ``joint``.
        label: Legend text.
        joint: Joint name of a JointState array element (its index is :data:`JOINTS`').
    """

    topic: str
    field: str
    label: str
    joint: str | None = None

    def foxglove_path(self) -> str:
        """Foxglove's message path (``/topic.a.b``, an array element by index)."""
        if self.joint is None:
            return f"{self.topic}.{self.field}"
        return f"{self.topic}.{self.field}[{JOINTS.index(self.joint)}]"

    def plotjuggler_name(self) -> str:
        """PlotJuggler's curve name (``/topic/a/b``; JointState: ``/topic/<joint>/<field>``)."""
        if self.joint is None:
            return f"{self.topic}/{self.field.replace('.', '/')}"
        return f"{self.topic}/{self.joint}/{self.field}"


#: Joint order of the actuators' JointState messages (usv_msgs_py.joint_state).
JOINTS = ACTUATOR_NAMES


def _xyz(topic: str, base: str, what: str, names: tuple[str, str, str]) -> tuple[Series, ...]:
    return tuple(Series(topic, f"{base}.{c}", f"{what} {n}") for c, n in zip("xyz", names))


#: The plots of both layouts: (tab, title, series).
PLOTS: tuple[tuple[str, str, tuple[Series, ...]], ...] = (
    ("tracking", "position error [m] (world)",
     _xyz("/controller/tracking_error", "vector", "error", ("x", "y", "-"))[:2]),
    ("tracking", "heading error [rad]",
     (Series("/controller/tracking_error", "vector.z", "heading error"),)),
    ("tracking", "sliding variable s",
     _xyz("/controller/sliding_surface", "vector", "s", ("x", "y", "psi"))),
    ("forces", "surge force X [N] (body)",
     (Series("/controller/command", "wrench.force.x", "commanded X"),
      Series("/ground_truth/applied_wrench", "wrench.force.x", "applied X"))),
    ("forces", "sway force Y [N] (body)",
     (Series("/controller/command", "wrench.force.y", "commanded Y"),
      Series("/ground_truth/applied_wrench", "wrench.force.y", "applied Y"))),
    ("forces", "yaw moment N [N m] (body)",
     (Series("/controller/command", "wrench.torque.z", "commanded N"),
      Series("/ground_truth/applied_wrench", "wrench.torque.z", "applied N"))),
    ("uncertainty", "f̂ (RBF estimate) vs f_u (simulator)",
     _xyz("/controller/uncertainty_estimate", "vector", "f̂", ("x", "y", "psi"))
     + _xyz("/ground_truth/lumped_uncertainty", "vector", "f_u", ("x", "y", "psi"))),
    ("actuators", "propeller speeds [rad/s]",
     tuple(Series("/actuator_commands", "velocity", j.replace("_", " "), j)
           for j in JOINTS[:3])),
    ("actuators", "rudder angles [rad]",
     tuple(Series("/actuator_commands", "position", j.replace("_", " "), j)
           for j in JOINTS[3:])),
)
#: What the Foxglove 3D view draws (topic -> message type), in the ``odom`` frame.
SCENE_TOPICS = {"/odom": "nav_msgs/msg/Odometry", "/hull_marker": "visualization_msgs/msg/Marker",
                "/vessel_trail": "nav_msgs/msg/Path", "/reference_path": "nav_msgs/msg/Path"}
DIAGNOSTICS_TOPIC = "/diagnostics"
WORLD_FRAME = "odom"


def referenced_fields() -> list[tuple[str, str, str | None]]:
    """Every ``(topic, field, joint)`` a layout reads (scene and diagnostics: field ``""``)."""
    out = [(s.topic, s.field, s.joint) for _, _, series in PLOTS for s in series]
    out += [(t, "", None) for t in SCENE_TOPICS] + [(DIAGNOSTICS_TOPIC, "", None)]
    return out


def _plot(title: str, series: tuple[Series, ...]) -> fl.PlotPanel:
    return fl.PlotPanel(title=title, config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=s.foxglove_path(), label=s.label, enabled=True,
                             timestamp_method="headerStamp") for s in series],
        show_legend=True, legend_display="top", time_window_mode="sliding",
        following_view_width=20.0))


def foxglove_layout() -> str:
    """The Foxglove layout (JSON text, Foxglove's layout format)."""
    scene = fl.ThreeDeePanel(title="vessel in odom", config=fl.ThreeDeeConfig(
        follow_tf=WORLD_FRAME,
        topics={"/odom": fl.BaseRendererPoseTopicSettings(visible=True, type="arrow"),
                "/hull_marker": fl.BaseRendererRosMarkerTopicSettings(visible=True),
                "/vessel_trail": fl.BaseRendererPosesTopicSettings(visible=True, type="line",
                                                                   line_width=0.01),
                "/reference_path": fl.BaseRendererPosesTopicSettings(visible=True,
                                                                     type="line")}))
    diagnostics = fl.DiagnosticsSummaryPanel(
        title="diagnostics",
        config=fl.DiagnosticsSummaryConfig(topic_to_render=DIAGNOSTICS_TOPIC, sort_by_level=True))
    tabs: dict[str, list[fl.SplitItem]] = {}
    for tab, title, series in PLOTS:
        tabs.setdefault(tab, []).append(fl.SplitItem(content=_plot(title, series)))
    plots = fl.TabContainer(tabs=[
        fl.TabItem(title=tab, content=fl.SplitContainer(direction="column", items=items))
        for tab, items in tabs.items()])
    left = fl.SplitContainer(direction="column", items=[
        fl.SplitItem(proportion=3, content=scene), fl.SplitItem(proportion=1,
                                                                content=diagnostics)])
    layout = fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=1, content=left), fl.SplitItem(proportion=1, content=plots)]))
    return _pretty(layout.to_json())


def _pretty(text: str) -> str:
    import json

    return json.dumps(json.loads(text), indent=2, ensure_ascii=False) + "\n"


def plotjuggler_layout() -> str:
    """The PlotJuggler layout (XML text): one tab per :data:`PLOTS` tab, plots stacked."""
    root = ET.Element("root")
    widget = ET.SubElement(root, "tabbed_widget", {"name": "Main Window",
                                                   "parent": "main_window"})
    tabs: dict[str, list[tuple[str, tuple[Series, ...]]]] = {}
    for tab, title, series in PLOTS:
        tabs.setdefault(tab, []).append((title, series))
    colours = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b")
    for tab, plots in tabs.items():
        t = ET.SubElement(widget, "Tab", tab_name=tab, containers="1")
        container = ET.SubElement(t, "Container")
        splitter = ET.SubElement(container, "DockSplitter", orientation="-",
                                 count=str(len(plots)),
                                 sizes=";".join([f"{1 / len(plots):.6f}"] * len(plots)))
        for title, series in plots:
            area = ET.SubElement(splitter, "DockArea", name=title)
            plot = ET.SubElement(area, "plot", mode="TimeSeries", style="Lines")
            ET.SubElement(plot, "range", left="0", right="1", bottom="0", top="1")
            ET.SubElement(plot, "limitY")
            for i, s in enumerate(series):
                ET.SubElement(plot, "curve", name=s.plotjuggler_name(),
                              color=colours[i % len(colours)])
    ET.SubElement(widget, "currentTabIndex", index="0")
    ET.SubElement(root, "use_relative_time_offset", enabled="1")
    plugins = ET.SubElement(root, "Plugins")
    ET.SubElement(plugins, "plugin", ID="DataLoad MCAP")
    ET.SubElement(plugins, "plugin", ID="ROS2 Topic Subscriber")
    ET.SubElement(root, "previouslyLoaded_Datafiles")
    ET.indent(root, space=" ")
    return "<?xml version='1.0' encoding='UTF-8'?>\n" + ET.tostring(root, encoding="unicode") + "\n"


def _files() -> dict[str, str]:
    return {FOXGLOVE_FILE: foxglove_layout(), PLOTJUGGLER_FILE: plotjuggler_layout()}


def main(argv: list[str] | None = None) -> int:
    """Command line: write the layouts, or with ``--check`` report whether they are current."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dir", default=str(LAYOUT_DIR), help="layout folder")
    parser.add_argument("--check", action="store_true",
                        help="exit 1 when the files differ from this module's layouts")
    args = parser.parse_args(argv)
    folder = Path(args.dir)
    stale = [name for name, text in _files().items()
             if not (folder / name).is_file() or (folder / name).read_text() != text]
    if args.check:
        if stale:
            print(f"{folder}: {', '.join(stale)} differ from usv_control.viz.layouts; run "
                  "make docs", file=sys.stderr)
            return 1
        print(f"{folder}: layouts current")
        return 0
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in _files().items():
        (folder / name).write_text(text)
    print(f"{folder}: wrote {', '.join(_files())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
