"""What a caller chooses for a fractional operator: the initialisation and the memory model."""

from __future__ import annotations

import enum

__all__ = ["Initialisation", "MemoryKind"]


class Initialisation(enum.Enum):
    """How the operator treats the initial state of the signal.

    Attributes:
        RL: Plain Riemann–Liouville / GL with the lower terminal at the first sample.
        CAPUTO: Caputo-style: GL applied to ``x - p(k)`` where ``p`` is the discrete Taylor
            (Newton) polynomial of degree ``ceil(a) - 1`` through the first samples: ``p = x_0``
            for ``0 < a <= 1``, ``p = x_0 + k (x_1 - x_0)`` for ``1 < a <= 2`` (a streaming
            estimate of ``f(0) + t f'(0)``), and so on. For ``a <= 0`` it is identical to RL.
    """

    RL = "rl"
    CAPUTO = "caputo"


class MemoryKind(enum.Enum):
    """Memory model of a fractional operator (see ``make_operator``).

    Attributes:
        FULL: Exact GL over the whole history (cost and memory grow with run length).
        SHORT: GL over the last ``L`` samples; derivatives only (docs/paper.md#short-memory).
        BOUNDED: Bounded-cost approximation with constant cost and memory per step; the default
            for controllers.
    """

    FULL = "full"
    SHORT = "short"
    BOUNDED = "bounded"
