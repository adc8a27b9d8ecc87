"""Applications behind the ``usv`` command: offline experiment, bringup, DDS demo, bag commands.

The top layer: may import every other layer; nothing imports it.
"""
