"""Control core: fractional operators, RBF estimator, sliding-mode laws, references, bounds.

Pure numpy/scipy; imports only ``usv_control.params`` and ``usv_sim`` (never rclpy, nodes or apps).
"""
