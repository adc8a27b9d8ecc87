"""Analysis of tracking runs: run logs, metrics, figures and Markdown reports.

Pure numpy/scipy/matplotlib; imports only ``params``, ``control`` and ``usv_sim`` (never
``bags``, rclpy, nodes or apps).
"""
