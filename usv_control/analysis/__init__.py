"""Closed-loop runner (one vessel or a batch), run logs, metrics, figures and reports.

Pure numpy/scipy/matplotlib (and CasADi for the time-optimal manoeuvre of ``minimum_time``,
imported only when one is solved); imports only ``params``, ``control`` and ``usv_sim`` (never
``bags``, rclpy, nodes or apps).
"""
