"""The exact streaming GL operator, over the whole history or a sliding window (short memory).

Full memory: cost and memory grow linearly with the run length. Short memory: the GL sum over
the ``L`` most recent samples (derivatives only: the integral kernel does not decay).
"""

from __future__ import annotations

import numpy as np

from usv_control.control.fractional.caputo import CaputoShift, caputo_degree
from usv_control.control.fractional.common import (
    FLOAT,
    accept_sample,
    begin_prefill,
    check_count,
    check_dt,
    check_order,
)
from usv_control.control.fractional.options import Initialisation
from usv_control.control.fractional.weights import gl_weights

__all__ = ["GrunwaldLetnikov"]


class GrunwaldLetnikov:
    """Exact streaming GL operator, with full memory or short (sliding-window) memory.

    The history is stored newest-first in a preallocated buffer that is filled from its end
    towards index 0, so the most recent samples are always one contiguous slice and each output
    is a single dot product with the weights. With full memory the buffer and the weights grow by
    doubling (amortised O(1) per step; cost per step and memory are O(k)). With short memory the
    buffer has a fixed size of ``2 L`` rows and the newest ``L - 1`` samples are moved back to its
    end when it fills (amortised O(1) copies per step, O(L) per dot product).

    Args:
        order: Order ``a`` (dimensionless; > 0 derivative, < 0 integral, 0 identity).
        dt: Sample period in seconds (> 0).
        memory: ``None`` for full memory, or ``L >= 1``: use the ``L`` most recent samples
            (including the current one), i.e. the lower terminal moves to ``t_k - (L - 1) dt``.
            Short memory is refused for ``a < 0``: the integral kernel does not decay
            (docs/paper.md#short-memory).
        initialisation: ``Initialisation.RL`` or ``Initialisation.CAPUTO``.
        batch_axis: The first axis of a sample indexes independent signals (the vessels of a
            batch): each keeps its own contiguous history, and its output is bit for bit that
            of an operator fed that row alone.

    Raises:
        ValueError: For a non-finite order, ``dt <= 0``, ``memory < 1`` or short memory with a
            negative order.
    """

    _INITIAL_CAPACITY = 1024

    def __init__(self, order: float, dt: float, memory: int | None = None,
                 initialisation: Initialisation = Initialisation.RL,
                 batch_axis: bool = False) -> None:
        self.order = check_order(order)
        self.batch_axis = bool(batch_axis)
        self.dt = check_dt(dt)
        self.initialisation = Initialisation(initialisation)
        if memory is not None:
            memory = check_count(memory, "memory")
            if self.order < 0.0:
                raise ValueError(
                    f"short memory is not valid for fractional integrals (order {self.order} < 0):"
                    " the kernel (t - tau)^(-a-1) does not decay; use full or bounded memory"
                    " (docs/paper.md#short-memory)")
        self.memory = memory
        self._scale = self.dt ** (-self.order)
        self._caputo = CaputoShift(caputo_degree(self.order, self.initialisation))
        self._shape: tuple[int, ...] | None = None
        self.reset()

    def reset(self) -> None:
        """Forget the whole history (the next sample becomes ``t = 0``); keeps the allocation."""
        self._k = 0
        self._caputo.reset()
        if self._shape is not None:
            self._pos = self._capacity

    @property
    def steps(self) -> int:
        """Number of samples pushed since construction or the last ``reset``."""
        return self._k

    @property
    def memory_bytes(self) -> int:
        """Bytes held in arrays (history buffer, weights, initial-value state)."""
        if self._shape is None:
            return 0
        return int(self._hist.nbytes + self._w.nbytes + self._caputo.nbytes())

    def _allocate(self, shape: tuple[int, ...]) -> None:
        if self.batch_axis and len(shape) < 1:
            raise ValueError("an operator with batch_axis needs samples of shape (N, ...)")
        self._shape = shape
        self._ndim = len(shape)
        cap = 2 * self.memory if self.memory is not None else self._INITIAL_CAPACITY
        nw = self.memory if self.memory is not None else cap
        if self.batch_axis:  # (N, cap, cols): one contiguous history per row of the batch
            self._flat = (shape[0], int(np.prod(shape[1:])))
            self._set_hist(np.zeros((shape[0], cap, self._flat[1]), dtype=FLOAT))
        else:
            self._set_hist(np.zeros((cap, *shape), dtype=FLOAT))
        self._w = np.ascontiguousarray(gl_weights(self.order, nw) * self._scale)
        self._pos = cap

    def _set_hist(self, hist: np.ndarray) -> None:
        self._hist = hist
        if self.batch_axis:
            self._hist2 = hist
        else:
            self._hist2 = hist.reshape(hist.shape[0], -1) if self._ndim > 1 else hist

    @property
    def _capacity(self) -> int:
        return self._hist.shape[1 if self.batch_axis else 0]

    def _make_room(self) -> None:
        """Called when the newest slot reached index 0: grow (full) or move back (short)."""
        hist = self._hist
        cap = self._capacity
        lead = (slice(None),) if self.batch_axis else ()  # the time axis follows the batch
        if self.memory is None:
            new_cap = 2 * cap
            shape = list(hist.shape)
            shape[len(lead)] = new_cap
            new = np.zeros(shape, dtype=FLOAT)
            new[(*lead, slice(new_cap - cap, None))] = hist
            self._set_hist(new)
            self._pos = new_cap - cap
            self._grow_weights(cap, new_cap)
        else:
            keep = self.memory - 1
            if keep:
                hist[(*lead, slice(cap - keep, None))] = hist[(*lead, slice(None, keep))]
            self._pos = cap - keep

    def _grow_weights(self, cap: int, new_cap: int) -> None:
        """Extend the (pre-scaled) weights with the same recursion, from ``w_{cap-1}``."""
        w = np.empty(new_cap, dtype=FLOAT)
        w[:cap] = self._w
        j = np.arange(cap, new_cap, dtype=FLOAT)
        w[cap:] = self._w[cap - 1] * np.cumprod(1.0 - (self.order + 1.0) / j)
        self._w = w

    def update(self, x: float | np.ndarray) -> float | np.ndarray:
        """Push sample ``x_k`` and return ``D^a x`` at ``t_k = k dt``.

        Args:
            x: Sample, a scalar or an array whose shape stays fixed between calls (e.g. ``(3,)``).

        Returns:
            ``D^a x(t_k)`` (units of ``x`` times ``s^-a``): a python float for scalar input, else
            a new array of the input's shape.

        Raises:
            ValueError: If the shape of ``x`` differs from that of the first sample.
        """
        xa = accept_sample(self, x)
        k = self._k
        if self._caputo.m:
            xa = self._caputo(xa, k)
        if self._pos == 0:
            self._make_room()
        pos = self._pos - 1
        self._pos = pos
        n = k + 1
        if self.memory is not None and n > self.memory:
            n = self.memory
        self._k = k + 1
        if self.batch_axis:  # one product per row of the batch
            self._hist[:, pos] = xa.reshape(self._flat)
            return np.matmul(self._w[:n], self._hist[:, pos:pos + n]).reshape(self._shape)
        self._hist[pos] = xa
        y = self._w[:n] @ self._hist2[pos:pos + n]
        if self._ndim == 0:
            return float(y)
        if self._ndim > 1:
            return y.reshape(self._shape)
        return y

    def _prefill(self, history: np.ndarray) -> None:
        """Bulk-load past samples (a benchmarking/test helper, not for the control loop).

        Equivalent to calling ``update`` on each row of ``history`` (oldest first) and discarding
        the outputs, at the cost of a few vectorised passes. Only valid on a fresh (or freshly
        reset) operator.

        Args:
            history: Array of shape ``(K, *sample_shape)``, oldest sample first.

        Raises:
            ValueError: If the operator has already seen samples or the row shape is wrong.
        """
        if self.batch_axis:
            raise NotImplementedError("_prefill of an operator with batch_axis")
        h, count = begin_prefill(self, history)
        if self._caputo.m:
            h = self._caputo.bulk(h)
        if self.memory is not None:
            h = h[-self.memory:]
        while self._hist.shape[0] < h.shape[0] + 1:
            self._pos = 0
            self._make_room()
        cap = self._hist.shape[0]
        self._hist[cap - h.shape[0]:] = h[::-1]
        self._pos = cap - h.shape[0]
        self._k = count
