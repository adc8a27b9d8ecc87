"""Closed-loop runner (one vessel or a batch), run logs, metrics, figures and reports.

Pure numpy/scipy/matplotlib; imports only ``params``, ``control`` and ``usv_sim`` (never
``bags``, rclpy, nodes or apps).
"""
