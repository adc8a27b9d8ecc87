"""Streaming Grünwald–Letnikov fractional derivatives and integrals for a fixed-rate controller.

All operators here act on a sampled signal ``x_k = x(t_k)``, ``t_k = k dt`` (``dt`` in seconds),
pushed one sample at a time with ``update``. For an order ``a`` (any real number; ``a > 0`` is a
derivative, ``a < 0`` an integral, ``a = 0`` the identity) the output at step ``k`` is the
Grünwald–Letnikov (GL) sum (docs/paper.md#gl-weights),

    D^a x(t_k) ~= dt^(-a) * sum_{j=0..k} w_j x_{k-j},   w_0 = 1,  w_j = w_{j-1} (1 - (a+1)/j),

which is the Riemann–Liouville (RL) operator with its lower terminal at the first sample (samples
before it count as zero), first-order accurate in ``dt``. Output units are those of ``x`` times
``s^(-a)``.

Three memory models (see ``MemoryKind`` and ``make_operator``):

* ``GrunwaldLetnikov(memory=None)``: the exact GL sum over the whole history. Cost and memory grow
  linearly with the run length (amortised O(1) growth of the buffers, one dot product per step).
* ``GrunwaldLetnikov(memory=L)``: short memory, the GL sum over the ``L`` most recent samples
  (derivatives only, docs/paper.md#short-memory).
* ``BoundedGrunwaldLetnikov``: constant cost and memory per step. The order is split as
  ``a = n + r`` (integer ``n``, ``|r| < 1``); the integer part is exact (backward differences or
  running sums), the fractional part keeps an exact window of recent samples and represents the
  older history by a sum of exponentials obtained from an exact integral representation of the GL
  weights (details in ``docs/fractional.md``). Relative weight error about 2e-10 over a horizon
  of 10^4 hours at 1 kHz; history older than that is forgotten gradually.

``Initialisation.CAPUTO`` subtracts the initial values before the GL sum, which turns the RL
operator into a Caputo-type operator (docs/paper.md#rl-and-caputo).

Modules: ``options`` (``Initialisation``, ``MemoryKind``), ``weights`` (``gl_weights``),
``caputo`` (the initial-value shift), ``exact`` (``GrunwaldLetnikov``, full or short memory),
``bounded`` (``BoundedGrunwaldLetnikov``, sum-of-exponentials tail), ``factory``
(``make_operator``) and ``common`` (argument checks shared by the operators).
"""

from __future__ import annotations

from usv_control.control.fractional.bounded import BoundedGrunwaldLetnikov
from usv_control.control.fractional.exact import GrunwaldLetnikov
from usv_control.control.fractional.factory import make_operator
from usv_control.control.fractional.options import Initialisation, MemoryKind
from usv_control.control.fractional.weights import gl_weights

__all__ = [
    "BoundedGrunwaldLetnikov",
    "GrunwaldLetnikov",
    "Initialisation",
    "MemoryKind",
    "gl_weights",
    "make_operator",
]
