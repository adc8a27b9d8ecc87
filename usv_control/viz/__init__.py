"""What people look at while a vessel runs: the live Foxglove view and the shipped layouts.

:mod:`~usv_control.viz.hull` draws the waterline outline of a hull (numpy),
:mod:`~usv_control.viz.bridge` holds the ROS-free rules of the ``usv_foxglove`` node (which topics
it serves, the ``ros2msg`` schema of a type) and
:mod:`~usv_control.viz.layouts` builds the Foxglove and PlotJuggler layouts of ``layouts/``
(``make docs`` writes them, a test checks them against a recorded bag). See ``docs/live_view.md``.
"""
