"""usv_control: fixed-time fractional-order sliding mode tracking for USVs on ROS 2.

Layers, lowest first (the rules between them are drawn in ``docs/architecture.md`` and checked
by ``test/test_layering.py``):

* ``params``    declared parameters (description, range) used by every layer;
* ``control``   the laws: fractional operators, RBF estimator, controllers, references, bounds;
* ``estimation`` the state observer (EKF on the vessel model: pose, body velocity, force bias);
* ``analysis``  the closed-loop runner (one vessel or a batch), run logs, metrics, plots, reports;
* ``config``    the typed schema of the YAML files in ``config/`` (nodes and scenarios);
* ``studies``   studies over many closed-loop runs, one subpackage each (``tuning``: usv tune);
* ``bags``      rosbag2/MCAP I/O, info, analysis from bags, export, replay;
* ``viz``       the live view's rules (served topics, schemas), the hull
  outline and the shipped Foxglove / PlotJuggler layouts;
* ``nodes``     the ROS 2 nodes (thin: messages and parameters around the core);
* ``apps``      the ``usv`` command line: experiment, bringup, demo.

``params``, ``control``, ``estimation``, ``analysis``, ``config`` and ``studies`` are the pure
core: no rclpy, no ROS message types, no bag libraries.
"""
