"""Element-wise kernels written once, evaluated on Python floats or on numpy arrays.

The control laws' nonlinearities (the patched powers ``lambda_i``, the switching-exponent
reaching law) are piecewise. Each is written once as a *kernel*: a function of floats or
arrays whose pieces (the formulas) and conditions (which piece applies) are written once, in
arithmetic, comparisons, ``abs`` and the helpers below; a float evaluates the piece its
condition picks, an array evaluates the pieces and selects (:func:`select`, ``np.where``).
:func:`elementwise` then evaluates a kernel either element by element on Python floats (one
vessel's three axes, or a small batch: scalar Python beats numpy's per-call cost there) or
once on whole arrays (a batch of vessels, shape ``(N, 3)``). Both are the same formula in IEEE
double precision, bit for bit: ``+ - * /`` and comparisons are exact IEEE operations in both,
and powers go through :func:`power`, which on arrays calls the C library's ``pow`` (as Python's
``**`` does) instead of numpy's vectorised one (which rounds differently in about 5 % of the
cases on AVX-512 machines). Bit-for-bit equality matters: the commanded force is
ill-conditioned near the sliding surface (``|s|^{0.6}`` under a fractional derivative), so a
1-ulp difference moves ``tau`` by up to ~1e-3 N (docs/batch.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from itertools import repeat

import numpy as np

__all__ = ["SCALAR_MAX", "clip_unit", "elementwise", "elementwise1", "fast_power", "matvec3",
           "power", "remainder_2pi", "select", "sgn"]

#: Arrays of at most this many elements are evaluated on Python floats. Measured (FTFOSMC
#: surface and reaching law): floats ~1.2 us per element, arrays ~70 us plus ~0.3 us per
#: element, so floats win up to about 60 elements (20 vessels).
SCALAR_MAX = 60


def power(base, exponent):
    """``base ** exponent`` (``base >= 0``) rounded as the C library's ``pow`` rounds it.

    For floats this is ``base ** exponent``. For arrays it is the same function element by
    element (about 0.05 us each), where the result cannot overflow; elements whose result would
    (or that are inf or NaN) get numpy's power instead (inf, NaN), so that a diverging vessel
    cannot raise for a whole batch.
    """
    if base.__class__ is float:
        return base**exponent
    with np.errstate(divide="ignore", invalid="ignore"):
        safe = np.log2(base) * exponent < 1000.0  # False for inf and NaN
    if safe.all():
        return _c_pow(base, exponent)
    with np.errstate(over="ignore", invalid="ignore"):
        out = np.power(base, exponent)
    out[safe] = _c_pow(base[safe], np.broadcast_to(exponent, out.shape)[safe])
    return out


def _c_pow(base: np.ndarray, exponent) -> np.ndarray:
    """The C library's pow element by element (Python's float ``**``), no overflow."""
    b = base.ravel().tolist()
    if isinstance(exponent, np.ndarray) and exponent.ndim:
        out = np.fromiter(map(pow, b, np.broadcast_to(exponent, base.shape).ravel().tolist()),
                          float, len(b))
    else:
        out = np.fromiter(map(pow, b, repeat(float(exponent))), float, len(b))
    return out.reshape(base.shape)


def fast_power(base, exponent):
    """``base ** exponent`` for floats (the C library) and numpy's vectorised power for arrays.

    About 30 times faster than :func:`power` on arrays, but numpy rounds about 5 % of the
    results differently in the last bit (AVX-512 machines), so a batch evaluated with it no
    longer matches single runs bit for bit (a batch controller's ``exact=False``).
    """
    if base.__class__ is float:
        return base**exponent
    with np.errstate(over="ignore", invalid="ignore"):
        return np.power(base, exponent)


_TWO_PI = 2.0 * math.pi
_PI = math.pi


def remainder_2pi(x):
    """IEEE remainder of ``x`` by ``2 pi``, in ``[-pi, pi]`` (``math.remainder`` on floats).

    On arrays: ``fmod`` (exact) folded into ``[-pi, pi]`` (exact, Sterbenz), which is
    ``math.remainder`` element by element except at the exact ties ``|x| = (2k + 1) pi``.
    """
    if x.__class__ is float:
        return math.remainder(x, _TWO_PI)
    r = np.fmod(x, _TWO_PI)
    r = np.where(r > _PI, r - _TWO_PI, r)
    return np.where(r < -_PI, r + _TWO_PI, r)


def matvec3(m, x0, x1, x2) -> tuple:
    """``m @ [x0, x1, x2]`` as three sums ``(m_i0 x0 + m_i1 x1) + m_i2 x2``, in this order.

    ``m`` is a 3 x 3 matrix (nested sequences of floats, or a ``(3, 3)`` array) or a stack
    whose entries ``m[..., i, j]`` are ``(N,)`` columns; ``x0, x1, x2`` are floats or ``(N,)``
    columns. Separate IEEE multiplies and adds, no BLAS: a float and a column give the same
    bits on every CPU, where a 3 x 3 BLAS product rounds by kernel (FMA or not, the order of
    the sum), which OpenBLAS picks by processor and by the shape of the call (docs/batch.md).
    """
    (a, b, c), (d, e, f), (g, h, i) = m
    return ((a * x0 + b * x1) + c * x2, (d * x0 + e * x1) + f * x2,
            (g * x0 + h * x1) + i * x2)


def select(cond, if_true, if_false):
    """``if_true`` where ``cond`` holds, else ``if_false`` (a float ``cond`` or an array).

    ``if_true`` and ``if_false`` may be tuples of equal length: then a tuple is returned,
    selected item by item (one call for several results of one branch).
    """
    if cond.__class__ is bool:
        return if_true if cond else if_false
    if if_true.__class__ is tuple:
        return tuple(np.where(cond, a, b) for a, b in zip(if_true, if_false))
    return np.where(cond, if_true, if_false)


def sgn(x):
    """``sign(x)`` in {-1, 0, 1} as a float (or float array); ``sgn(x) * y`` is exact."""
    return (x > 0.0) * 1.0 - (x < 0.0)


def clip_unit(x):
    """``clip(x, -1, 1)`` for a float or an array."""
    if x.__class__ is float:
        return -1.0 if x < -1.0 else (1.0 if x > 1.0 else x)
    return np.clip(x, -1.0, 1.0)


def elementwise(kernel: Callable[..., tuple], *arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    """Evaluate ``kernel`` element-wise over equally shaped ``arrays``.

    Args:
        kernel: Function of floats (or arrays) returning a tuple of results.
        arrays: Arguments, all of one shape.

    Returns:
        One array per result of ``kernel``, of the arguments' shape. Arrays of at most
        :data:`SCALAR_MAX` elements are evaluated on Python floats, larger ones in one call
        (and small ones too when a float power overflows, so that one element's overflow
        gives ``inf`` there instead of an exception for all of them).
    """
    first = arrays[0]
    if first.size > SCALAR_MAX or first.size == 0:
        return kernel(*arrays)
    try:
        if len(arrays) == 2 and first.shape == (3,):  # one vessel's three axes: the hot path
            r0, r1, r2 = map(kernel, first.tolist(), arrays[1].tolist())
            if len(r0) == 2:
                return np.array((r0[0], r1[0], r2[0])), np.array((r0[1], r1[1], r2[1]))
            return tuple(map(np.array, zip(r0, r1, r2)))
        if first.ndim == 1:
            return tuple(map(np.array, zip(*map(kernel, *[a.tolist() for a in arrays]))))
        shape = first.shape
        rows = zip(*map(kernel, *[a.ravel().tolist() for a in arrays]))
        return tuple(np.array(col).reshape(shape) for col in rows)
    except OverflowError:  # a float power overflowed: numpy gives inf (and a warning)
        return kernel(*arrays)


def elementwise1(kernel: Callable, x: np.ndarray) -> np.ndarray:
    """:func:`elementwise` for a kernel of one argument and one (not tupled) result."""
    if x.size > SCALAR_MAX or x.size == 0:
        return kernel(x)
    try:
        if x.shape == (3,):  # one vessel's three axes: the hot path
            r0, r1, r2 = map(kernel, x.tolist())
            return np.array((r0, r1, r2))
        if x.ndim == 1:
            return np.array(list(map(kernel, x.tolist())))
        return np.array(list(map(kernel, x.ravel().tolist()))).reshape(x.shape)
    except OverflowError:
        return kernel(x)
