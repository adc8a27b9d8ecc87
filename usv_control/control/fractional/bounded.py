"""GL operator with bounded cost: exact integer part and window, sum-of-exponentials tail.

The order is split as ``a = n + r`` (integer ``n``, ``|r| < 1``); the integer part is exact
(backward differences or running sums), the fractional part keeps an exact window of recent
samples and represents the older history by a sum of exponentials obtained from an exact
integral representation of the GL weights (details in ``docs/fractional.md``).
"""

from __future__ import annotations

import math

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

__all__ = ["BoundedGrunwaldLetnikov"]


def _soe_nodes(r: float, exact_window: int, horizon_steps: float,
               node_step: float) -> tuple[np.ndarray, np.ndarray]:
    """Sum-of-exponentials tail of the GL weights of order ``r`` (``0 < |r| < 1``).

    For ``j >= 1``: ``w_j = -(sin(pi r)/pi) int_0^inf exp(-u j) exp(u r) (1 - exp(-u))^r du``
    (Beta-function integral). With ``u = e^x`` and the trapezoid rule of step ``node_step`` in
    ``x`` this becomes ``w_j ~= sum_l c_l exp(-u_l j)``. Nodes run from ``u_top = 36 / N0``
    (beyond it ``exp(-u N0)`` is below 1e-15 of the peak) down to ``u_bot ~ 1e-2 /
    horizon_steps``; the infinite remainder of trapezoid nodes below ``u_bot`` (where the
    integrand is ``u^r`` to machine precision) is a geometric series whose first four moments are
    matched by a 2-point Gauss rule, so the weights decay exponentially (graceful forgetting)
    only well beyond the horizon.

    Returns:
        ``(u, c)``: decay rates per sample and coefficients scaled for the tail recursion, i.e.
        ``w_j ~= sum_l c_l exp(-u_l (j - N0))`` for ``j >= N0``.
    """
    n0 = exact_window
    pref = -math.sin(math.pi * r) / math.pi
    x_top = math.log(36.0 / n0)
    x_bot = math.log(1e-2 / horizon_steps)
    count = max(int(math.ceil((x_top - x_bot) / node_step)), 1) + 1
    x = x_top - node_step * np.arange(count, dtype=FLOAT)
    u = np.exp(x)
    log_c = (math.log(node_step) + x + r * u + r * np.log(-np.expm1(-u)) - u * n0)
    c = pref * np.exp(log_c)
    # Remainder: the trapezoid nodes x_b - h m (m >= 1) that are left out, with weights
    # h u^(1+r). Their moments S_p = sum_m h u_m^(1+r+p) are geometric series; in units of
    # u_b = exp(x_b) and normalised by S_0 they are q_p (1 - q_0) / (q_0 (1 - q_p)),
    # q_p = exp(-(1+r+p) h). A 2-point Gauss rule for this discrete measure matches S_0..S_3.
    xb = float(x[-1])
    u_b = math.exp(xb)
    q = [math.exp(-(1.0 + r + p) * node_step) for p in range(4)]
    one_minus_q = [-math.expm1(-(1.0 + r + p) * node_step) for p in range(4)]
    s0 = node_step * math.exp((1.0 + r) * xb) * q[0] / one_minus_q[0]
    m = [q[p] * one_minus_q[0] / (q[0] * one_minus_q[p]) for p in range(4)]
    a0, a1 = np.linalg.solve(np.array([[m[0], m[1]], [m[1], m[2]]]), -np.array([m[2], m[3]]))
    disc = math.sqrt(a1 * a1 - 4.0 * a0)
    v = np.array([(-a1 - disc) / 2.0, (-a1 + disc) / 2.0])
    cv = np.linalg.solve(np.vstack([np.ones(2), v]), np.array(m[:2]))
    u_lump = v * u_b
    c_lump = pref * s0 * cv * np.exp(-u_lump * n0)
    return np.concatenate([u, u_lump]), np.concatenate([c, c_lump])


class BoundedGrunwaldLetnikov:
    """GL operator with cost and memory per step independent of the run length.

    Design (derivation in ``docs/fractional.md``): split ``a = n + r`` with ``n = trunc(a)`` and
    ``|r| < 1``. Since ``(1 - z)^a = (1 - z)^n (1 - z)^r``, the GL weights factor exactly as
    ``w^(a) = w^(n) * w^(r)`` (convolution), so the operator is ``n`` backward differences (or
    ``|n|`` running sums) followed by the GL sum of order ``r``; only the old-history tail of the
    latter is approximated. Its weights are ``w_j ~= sum_l c_l exp(-u_l (j - N0))`` for
    ``j >= N0`` (sum of exponentials from an exact integral representation), so the tail is
    ``sum_l c_l z_l`` with ``z_l = sum_{j >= N0} exp(-u_l (j - N0)) x_{k-j}``.

    The modes ``z_l`` are advanced in blocks of ``B`` samples: between two folds the exact
    window grows from ``N0`` to ``N0 + B - 1`` samples, and the tail contribution for each phase
    of the block is precomputed at the fold. A normal step is one row write, one dot product
    (``N0 + p`` rows) and one addition; every ``B``-th step also folds ``B`` samples into the
    modes (two small matrix products). Cost and memory do not depend on the run length.

    Accuracy: the tail weights have a relative error below about 2e-10 for lags up to the
    horizon (``horizon_s / dt`` samples), about 4e-9 up to 10 horizons and 1e-5 at 100
    horizons; history older than that is forgotten smoothly (its weights decay exponentially).

    Args:
        order: Order ``a`` (dimensionless; > 0 derivative, < 0 integral, 0 identity).
        dt: Sample period in seconds (> 0).
        initialisation: ``Initialisation.RL`` or ``Initialisation.CAPUTO``.
        exact_window: ``N0``, minimum number of most recent samples treated exactly (>= 1).
        block: ``B``, fold period in samples (>= 1). Larger values make the rare fold steps
            dearer and the window a little longer; 128 keeps fold steps below 1 % of the steps.
        horizon_s: Run length in seconds up to which the tail keeps its full accuracy
            (default 3.6e7 s = 10^4 hours).
        node_step: Trapezoid step in ``log u`` (smaller: more nodes, more accurate; 0.35 gives
            about 2e-10, 0.45 about 1e-7, 0.55 about 3e-6 relative weight error).
        batch_axis: The first axis of a sample indexes independent signals (the vessels of a
            batch): each keeps its own contiguous window, modes and tail, and its output is
            bit for bit that of an operator fed that row alone (docs/batch.md).

    Raises:
        ValueError: For a non-finite order, ``dt <= 0`` or invalid tuning values.
    """

    def __init__(self, order: float, dt: float,
                 initialisation: Initialisation = Initialisation.RL, *,
                 exact_window: int = 128, block: int = 128, horizon_s: float = 3.6e7,
                 node_step: float = 0.35, batch_axis: bool = False) -> None:
        self.order = check_order(order)
        self.batch_axis = bool(batch_axis)
        self.dt = check_dt(dt)
        self.initialisation = Initialisation(initialisation)
        self.exact_window = check_count(exact_window, "exact_window")
        self.block = check_count(block, "block")
        horizon_s = float(horizon_s)
        if not (math.isfinite(horizon_s) and horizon_s > 0.0):
            raise ValueError(f"horizon_s must be a finite positive number of seconds, got "
                             f"{horizon_s!r}")
        node_step = float(node_step)
        if not (math.isfinite(node_step) and 0.0 < node_step <= 2.0):
            raise ValueError(f"node_step must lie in (0, 2], got {node_step!r}")
        self.horizon_s = horizon_s
        self.node_step = node_step
        a = self.order
        n = int(a)  # truncation toward zero
        r = a - n
        self._n = n
        self._r = r
        self._scale = self.dt ** (-a)
        m = caputo_degree(a, self.initialisation)
        # For n >= 1 the Caputo shift is fused with the differences: the n-th backward
        # difference of x - p(k) is that of x minus Delta^n x_0 (degree-n p, r > 0) or minus 0
        # (degree n - 1, r = 0) for k >= m, and zero for k < m.
        self._fused_m = m if n >= 1 else 0
        self._caputo = CaputoShift(0 if n >= 1 else m)
        self._c0: np.ndarray | None = None
        n0, nb = self.exact_window, self.block
        if r != 0.0:
            horizon_steps = max(horizon_s / self.dt, 10.0 * (n0 + nb))
            u, c = _soe_nodes(r, n0, horizon_steps, node_step)
            self._u = u
            self._c = c * self._scale
            self._w = gl_weights(r, n0 + nb) * self._scale
            # E[l, i] = exp(-u_l i), i = 0..B: injection of a block and tail per phase
            self._e = np.exp(-np.outer(u, np.arange(nb + 1, dtype=FLOAT)))
            self._m = np.expm1(-u * nb)  # z <- z + (e^(-uB) - 1) z keeps tiny rates exact
        else:
            self._u = self._c = self._w = self._m = np.zeros(0, dtype=FLOAT)
            self._e = np.zeros((0, 0), dtype=FLOAT)
        self._shape: tuple[int, ...] | None = None
        self._k = 0
        self._p = 0

    @property
    def n_nodes(self) -> int:
        """Number of exponential modes representing the tail (0 for an integer order)."""
        return int(self._u.size)

    @property
    def steps(self) -> int:
        """Number of samples pushed since construction or the last ``reset``."""
        return self._k

    @property
    def memory_bytes(self) -> int:
        """Bytes held in arrays (window, modes, tail table, weights, integer-part state)."""
        arrays = [self._u, self._c, self._w, self._e, self._m]
        if self._shape is not None:
            arrays += [self._buf, self._z, self._tmp, self._tail, *self._int_state]
        if self._c0 is not None:
            arrays.append(self._c0)
        return int(sum(x.nbytes for x in arrays) + self._caputo.nbytes())

    def reset(self) -> None:
        """Forget the whole history (the next sample becomes ``t = 0``); keeps the allocation."""
        self._k = 0
        self._p = 0
        self._c0 = None
        self._caputo.reset()
        if self._shape is not None:
            for x in (self._buf, self._z, self._tmp, self._tail, *self._int_state):
                x.fill(0.0)

    def _allocate(self, shape: tuple[int, ...]) -> None:
        if self.batch_axis and len(shape) < 1:
            raise ValueError("an operator with batch_axis needs samples of shape (N, ...)")
        self._shape = shape
        self._ndim = len(shape)
        # batch_axis: one stack entry per row of the batch, (N, rows, cols) buffers
        lead = shape[:1] if self.batch_axis else ()
        inner = shape[1:] if self.batch_axis else shape
        self._lead = lead
        self._flat = (*lead, int(np.prod(inner)))
        self._reshape = self._ndim > 1 or self.batch_axis
        cols = () if self._ndim == 0 else (int(np.prod(inner)),)
        n0, nb = self.exact_window, self.block
        self._int_state = [np.zeros(shape, dtype=FLOAT) for _ in range(abs(self._n))]
        fractional = self._r != 0.0
        rows = n0 + nb if fractional else 0
        nodes = self.n_nodes
        self._buf = np.zeros((*lead, rows, *cols), dtype=FLOAT)  # newest first from row B - p
        self._z = np.zeros((*lead, nodes, *cols), dtype=FLOAT)
        self._tmp = np.zeros((*lead, nodes, *cols), dtype=FLOAT)
        self._tail = np.zeros((*lead, nb if fractional else 0, *cols), dtype=FLOAT)
        col = (-1,) if self._ndim == 0 else (-1, 1)
        self._m_col = self._m.reshape(col)
        self._c_col = self._c.reshape(col)
        if fractional:
            # views used by the hot path, indexed by the phase p = 1..B
            at = (slice(None),) * len(lead)
            self._w_views = [None] + [self._w[:n0 + p] for p in range(1, nb + 1)]
            self._x_views = [None] + [self._buf[(*at, slice(nb - p, nb + n0))]
                                      for p in range(1, nb + 1)]
            self._row_views = [None] + [self._buf[(*at, nb - p)] for p in range(1, nb + 1)]
            self._tail_views = [None] + [self._tail[(*at, p - 1)] for p in range(1, nb + 1)]
            self._window_rows = (*at, slice(n0, n0 + nb))
            self._keep_to = (*at, slice(nb, nb + n0))
            self._keep_from = (*at, slice(0, n0))
            self._inject = self._e[:, :nb]
            self._phase = self._e[:, 1:].T

    def _fold(self) -> None:
        """Move the B samples that left the exact window into the modes; refresh the tail."""
        buf, z, tmp = self._buf, self._z, self._tmp
        np.multiply(z, self._m_col, out=tmp)
        z += tmp
        # lags N0 .. N0+B-1 enter with exp(-u (lag - N0)); a batch: one product per row
        z += np.matmul(self._inject, buf[self._window_rows])
        buf[self._keep_to] = buf[self._keep_from]  # the N0 newest start the next window
        np.multiply(z, self._c_col, out=tmp)
        np.matmul(self._phase, tmp, out=self._tail)  # tail at phase p: sum c_l e^(-u_l p) z_l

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
        if x.__class__ is np.ndarray and x.shape == self._shape and x.dtype == FLOAT:
            xa = x  # the hot path: the shape of the first sample, float64
        else:
            xa = accept_sample(self, x)
        k = self._k
        self._k = k + 1
        if self._caputo.m:
            xa = self._caputo(xa, k)
        # exact integer part: n backward differences, or |n| running sums (unscaled)
        n = self._n
        if n > 0:
            for prev in self._int_state:
                d = xa - prev
                prev[...] = xa
                xa = d
            m = self._fused_m
            if m:
                if k >= m:
                    if self._c0 is not None:
                        xa = xa - self._c0
                else:
                    if k == m - 1 and self._r != 0.0:
                        self._c0 = np.array(xa, dtype=FLOAT)  # Delta^n x_0
                    xa = np.zeros_like(xa)
        elif n < 0:
            for acc in self._int_state:
                acc += xa
                xa = acc
        if self._r == 0.0:
            y = xa * self._scale
        else:
            p = self._p
            if p == self.block:
                self._fold()
                p = 0
            p += 1
            self._p = p
            if self._ndim == 0:
                self._buf[self.block - p] = xa
                y = self._w_views[p] @ self._x_views[p]
                y += self._tail[p - 1]
                return float(y)
            if self._reshape:
                xa = xa.reshape(self._flat)
            self._row_views[p][...] = xa
            y = np.matmul(self._w_views[p], self._x_views[p])
            y += self._tail_views[p]
            if self._reshape:
                return np.reshape(y, self._shape)
            return y
        if self._ndim == 0:
            return float(y)
        return y

    def _prefill(self, history: np.ndarray, chunk: int = 8192) -> None:
        """Bulk-load past samples (a benchmarking/test helper, not for the control loop).

        Builds the state that ``update`` would have after the rows of ``history`` (oldest
        first), with vectorised passes: the modes are advanced ``chunk`` samples at a time.
        Equal to streaming up to rounding.

        Args:
            history: Array of shape ``(K, *sample_shape)``, oldest sample first.
            chunk: Samples per vectorised step of the mode recursion.

        Raises:
            ValueError: If the operator has already seen samples or the row shape is wrong.
        """
        if self.batch_axis:
            raise NotImplementedError("_prefill of an operator with batch_axis")
        h, count = begin_prefill(self, history)
        if count == 0:
            return
        if self._caputo.m:
            h = self._caputo.bulk(h)
        n = self._n
        for state in self._int_state:
            if n > 0:
                state[...] = h[-1]
                h = np.diff(h, axis=0, prepend=np.zeros((1, *h.shape[1:])))
            else:
                h = np.cumsum(h, axis=0)
                state[...] = h[-1]
        m = self._fused_m
        if m:
            if self._r != 0.0 and count >= m:
                self._c0 = np.array(h[m - 1], dtype=FLOAT)
            h = h.copy()
            h[:m] = 0.0
            if self._c0 is not None:
                h[m:] -= self._c0
        self._k = count
        if self._r == 0.0:
            return
        n0, nb = self.exact_window, self.block
        v = h.reshape(count, -1) if self._ndim > 1 else h
        p = (count - 1) % nb + 1
        k_fold = count - p  # index of the sample that followed the last fold (0: no fold)
        # modes: z = sum_{i <= k_fold - 1 - N0} exp(-u (k_fold - 1 - N0 - i)) v_i
        last = k_fold - 1 - n0
        z = np.zeros_like(self._z)
        if last >= 0:
            u_col = self._u.reshape((-1,) + (1,) * (v.ndim - 1))
            for start in range(0, last + 1, chunk):
                stop = min(start + chunk, last + 1)
                lag = (stop - 1) - np.arange(start, stop, dtype=FLOAT)
                z = np.exp(-self._u * (stop - start)).reshape(u_col.shape) * z
                z += np.exp(-np.outer(self._u, lag)) @ v[start:stop]
        self._z[...] = z
        np.multiply(self._z, self._c_col, out=self._tmp)
        np.matmul(self._phase, self._tmp, out=self._tail)
        # window rows B-p .. B+N0-1: v_{K-1}, v_{K-2}, ... (zeros before the first sample)
        self._buf.fill(0.0)
        rows = min(n0 + p, count)
        self._buf[nb - p:nb - p + rows] = v[count - rows:][::-1]
        self._p = p

    def _tail_weights(self, j: np.ndarray) -> np.ndarray:
        """Unscaled order-``r`` weights as represented by the operator (test helper).

        Args:
            j: Lags in samples (integers ``>= 0``).

        Returns:
            Exact weights for ``j < N0`` and the sum-of-exponentials weights for ``j >= N0``
            (lags between ``N0`` and ``N0 + B - 1`` are exact in some phases of a block).
        """
        if self._r == 0.0:
            raise ValueError("integer order: there is no fractional tail")
        j = np.asarray(j, dtype=FLOAT)
        n0 = self.exact_window
        out = np.empty_like(j)
        small = j < n0
        out[small] = self._w[j[small].astype(np.int64)] / self._scale
        out[~small] = np.exp(-np.outer(j[~small] - n0, self._u)) @ self._c / self._scale
        return out
