"""Studies over many closed-loop runs: the gain tuner (``tuning``), progress lines (``progress``).

A study is one subpackage: its settings (read from a section of a scenario file), its work
units (picklable, each runs closed loops through :mod:`usv_control.analysis`), its statistics
and its report. The command line in :mod:`usv_control.apps` only parses arguments and picks the
executor. Pure core: no ROS, no bag libraries.
"""
