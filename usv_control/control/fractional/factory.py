"""``make_operator``: the operator of a ``MemoryKind`` (full, short or bounded memory)."""

from __future__ import annotations

from usv_control.control.fractional.bounded import BoundedGrunwaldLetnikov
from usv_control.control.fractional.exact import GrunwaldLetnikov
from usv_control.control.fractional.options import Initialisation, MemoryKind

__all__ = ["make_operator"]


def make_operator(order: float, dt: float, memory: MemoryKind = MemoryKind.BOUNDED,
                  initialisation: Initialisation = Initialisation.RL,
                  short_window: int = 5000,
                  batch_axis: bool = False) -> GrunwaldLetnikov | BoundedGrunwaldLetnikov:
    """Build a streaming fractional operator ``D^order`` for sample period ``dt``.

    Args:
        order: Order ``a`` (dimensionless; > 0 derivative, < 0 integral, 0 identity).
        dt: Sample period in seconds (> 0).
        memory: ``MemoryKind`` (or its string value): FULL, SHORT or BOUNDED (default).
        initialisation: ``Initialisation`` (or its string value): RL or CAPUTO.
        short_window: Window length ``L`` in samples for ``MemoryKind.SHORT``.
        batch_axis: The first axis of a sample indexes independent signals (a batch of
            vessels), each with its own history; every row's output is bit for bit that of an
            operator fed that row alone.

    Returns:
        A ``GrunwaldLetnikov`` (FULL, SHORT) or ``BoundedGrunwaldLetnikov`` (BOUNDED).

    Raises:
        ValueError: For invalid arguments, including SHORT memory with a negative order.
    """
    kind = MemoryKind(memory)
    init = Initialisation(initialisation)
    if kind is MemoryKind.FULL:
        return GrunwaldLetnikov(order, dt, None, init, batch_axis)
    if kind is MemoryKind.SHORT:
        return GrunwaldLetnikov(order, dt, short_window, init, batch_axis)
    return BoundedGrunwaldLetnikov(order, dt, init, batch_axis=batch_axis)
