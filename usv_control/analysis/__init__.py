"""Closed-loop runner (one vessel or a batch), run logs, metrics, figures and reports.

Pure numpy/scipy/matplotlib (and CasADi for the time-optimal manoeuvre of ``minimum_time``,
imported only when one is solved).

Its place in the layering: docs/architecture.md (checked by test/test_layering.py).
"""
