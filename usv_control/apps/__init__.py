"""Applications behind the ``usv`` command: offline experiment, bringup, DDS demo, bag commands.

Its place in the layering: docs/architecture.md (checked by test/test_layering.py).
"""
