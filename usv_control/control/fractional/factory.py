"""``make_operator``: the operator of a ``MemoryKind`` (full, short or bounded memory)."""

from __future__ import annotations

from usv_control.control.fractional.bounded import BoundedGrunwaldLetnikov
from usv_control.control.fractional.exact import GrunwaldLetnikov
from usv_control.control.fractional.options import Initialisation, MemoryKind

__all__ = ["make_operator"]


def make_operator(order: float, dt: float, memory: MemoryKind = MemoryKind.BOUNDED,
                  initialisation: Initialisation = Initialisation.RL,
                  short_window: int = 5000) -> GrunwaldLetnikov | BoundedGrunwaldLetnikov:
    """Build a streaming fractional operator ``D^order`` for sample period ``dt``.

    Args:
        order: Order ``a`` (dimensionless; > 0 derivative, < 0 integral, 0 identity).
        dt: Sample period in seconds (> 0).
        memory: ``MemoryKind`` (or its string value): FULL, SHORT or BOUNDED (default).
        initialisation: ``Initialisation`` (or its string value): RL or CAPUTO.
        short_window: Window length ``L`` in samples for ``MemoryKind.SHORT``.

    Returns:
        A ``GrunwaldLetnikov`` (FULL, SHORT) or ``BoundedGrunwaldLetnikov`` (BOUNDED).

    Raises:
        ValueError: For invalid arguments, including SHORT memory with a negative order.
    """
    kind = MemoryKind(memory)
    init = Initialisation(initialisation)
    if kind is MemoryKind.FULL:
        return GrunwaldLetnikov(order, dt, None, init)
    if kind is MemoryKind.SHORT:
        return GrunwaldLetnikov(order, dt, short_window, init)
    return BoundedGrunwaldLetnikov(order, dt, init)
