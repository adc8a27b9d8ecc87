"""Identification of a vessel model from a recorded manoeuvre (``usv identify``).

``fit`` (the bounded least-squares fit in integral form, velocities from poses), ``validate``
(one-step and free-run prediction on held-out data) and ``report`` (the table and the figure).
The manoeuvre itself is :mod:`usv_control.control.excitation`; reading a bag is
:mod:`usv_control.bags.manoeuvre`. Pure core: no ROS. docs/identification.md.
"""
