"""Tests of usv_control.control.fractional against analytic cases (docs/paper.md#test-values)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import fftconvolve
from scipy.special import gamma, poch

from usv_control.control.fractional import (
    BoundedGrunwaldLetnikov,
    GrunwaldLetnikov,
    Initialisation,
    MemoryKind,
    gl_weights,
    make_operator,
)

CAPUTO = Initialisation.CAPUTO

# first GL coefficients w_0..w_5 (docs/paper.md#gl-weights)
GL_WEIGHTS_TABLE = {
    0.3: [1, -0.3, -0.105, -0.0595, -0.0401625, -0.02972025],
    0.5: [1, -0.5, -0.125, -0.0625, -0.0390625, -0.02734375],
    0.7: [1, -0.7, -0.105, -0.0455, -0.0261625, -0.01726725],
    1.7: [1, -1.7, 0.595, 0.0595, 0.0193375, 0.00889525],
    -0.7: [1, 0.7, 0.595, 0.5355, 0.4953375, 0.46561725],
    -1.7: [1, 1.7, 2.295, 2.8305, 3.3258375, 3.79145475],
}

# docs/paper.md#test-values: (a, power k of f = t^k, exact D^a f(1), |err| at h=1e-2,
# |err| at h=1e-3)
POWER_CASES = [
    (0.3, 1, 1.10054741, 1.154e-3, 1.155e-4),
    (0.3, 2, 1.29476165, 3.298e-3, 3.301e-4),
    (0.5, 1, 1.12837917, 1.410e-3, 1.410e-4),
    (0.7, 1, 1.11424251, 1.170e-3, 1.170e-4),
    (0.7, 2, 1.71421924, 7.794e-3, 7.799e-4),
    (1.7, 1, 0.33427275, 2.003e-3, 1.990e-4),
    (1.7, 2, 2.22848502, 5.703e-3, 5.685e-4),
    (-0.3, 1, 0.85710962, 1.669e-3, 1.671e-4),
    (-0.7, 1, 0.64738083, 3.848e-3, 3.852e-4),
    (-0.7, 2, 0.47954135, 4.539e-3, 4.532e-4),
    (-1.7, 1, 0.23977068, 5.526e-3, 5.505e-4),
    (-1.7, 2, 0.12960577, 4.114e-3, 4.080e-4),
]
CONSTANT_CASES = [  # f = 1
    (0.3, 0.77038318, 8.08e-4, 8.09e-5),
    (0.7, 0.33427275, 3.51e-4, 3.51e-5),
    (-0.7, 1.10054741, 6.54e-3, 6.55e-4),
]

KINDS = ["full", "bounded"]


def _op(kind: str, order: float, dt: float, init: Initialisation = Initialisation.RL):
    if kind == "full":
        return GrunwaldLetnikov(order, dt, None, init)
    return BoundedGrunwaldLetnikov(order, dt, init)


def _at_one(op, f, h: float) -> float:
    """Stream f(t_k) for t_k = 0, h, ..., 1 and return the output at t = 1."""
    n = round(1.0 / h)
    y = math.nan
    for k in range(n + 1):
        y = op.update(f(k * h))
    return y


def _exact_weights(r: float, j: np.ndarray) -> np.ndarray:
    """w_j = Gamma(j - r) / (Gamma(-r) Gamma(j + 1)), accurate for huge j."""
    return poch(np.asarray(j, dtype=float) + 1.0, -1.0 - r) / gamma(-r)


# --------------------------------------------------------------------------- weights


@pytest.mark.parametrize("order", sorted(GL_WEIGHTS_TABLE))
def test_gl_weights_match_spec_table(order):
    np.testing.assert_allclose(gl_weights(order, 6), GL_WEIGHTS_TABLE[order], rtol=1e-12, atol=0)


def test_gl_weights_special_orders():
    assert gl_weights(0.7, 0).shape == (0,)
    np.testing.assert_array_equal(gl_weights(0.7, 1), [1.0])
    np.testing.assert_allclose(gl_weights(2.0, 5), [1, -2, 1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(gl_weights(-1.0, 5), np.ones(5), atol=1e-15)
    np.testing.assert_array_equal(gl_weights(0.0, 4), [1, 0, 0, 0])
    # w^(a) * w^(-a) = delta (discrete inverse), and w^(a) = w^(1) * w^(a-1)
    n = 200
    conv = np.convolve(gl_weights(0.7, n), gl_weights(-0.7, n))[:n]
    np.testing.assert_allclose(conv, np.eye(1, n)[0], atol=1e-14)
    np.testing.assert_allclose(np.convolve([1.0, -1.0], gl_weights(0.7, n))[:n],
                               gl_weights(1.7, n), atol=1e-15)


# --------------------------------------------------------------------------- analytic cases


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize(("a", "p", "exact", "err2", "err3"), POWER_CASES)
def test_power_functions(kind, a, p, exact, err2, err3):
    assert gamma(p + 1) / gamma(p + 1 - a) == pytest.approx(exact, abs=1e-8)
    d_next = abs(gamma(p + 1) / gamma(p - a))  # |D^(a+1) t^p| at t = 1
    errors = []
    for h, tabulated in ((1e-2, err2), (1e-3, err3)):
        err = _at_one(_op(kind, a, h), lambda t: t**p, h) - exact
        assert abs(err) <= 1.2 * abs(a / 2) * h * d_next + 1e-12
        assert abs(err) == pytest.approx(tabulated, rel=2e-3)
        errors.append(abs(err))
    assert 9.5 < errors[0] / errors[1] < 10.5  # first order


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize(("a", "exact", "err2", "err3"), CONSTANT_CASES)
def test_constant(kind, a, exact, err2, err3):
    assert 1.0 / gamma(1 - a) == pytest.approx(exact, abs=1e-8)
    errors = []
    for h, tabulated in ((1e-2, err2), (1e-3, err3)):
        err = _at_one(_op(kind, a, h), lambda t: 1.0, h) - exact
        assert abs(err) <= 1.2 * tabulated
        assert abs(err) >= 0.8 * tabulated
        errors.append(abs(err))
    assert 9.5 < errors[0] / errors[1] < 10.5


@pytest.mark.parametrize("kind", KINDS)
def test_inverse_identity(kind):
    h = 1e-3
    integral, derivative = _op(kind, -0.7, h), _op(kind, 0.7, h)
    y = math.nan
    for k in range(1001):
        y = derivative.update(integral.update((k * h) ** 2))
    assert abs(y - 1.0) <= 1e-9


# --------------------------------------------------------------------------- RL vs Caputo


@pytest.mark.parametrize("kind", KINDS)
def test_caputo_vs_rl_half_order(kind):
    a, h = 0.5, 1e-3
    f = lambda t: 1.0 + t  # noqa: E731
    rl = _at_one(_op(kind, a, h), f, h)
    caputo = _at_one(_op(kind, a, h, CAPUTO), f, h)
    lead_t = abs(a / 2) * h / gamma(1.0 - a)  # |a/2| h |D^(a+1) t| at t = 1
    lead_1 = abs(a * (1 - a) / 2) * h / gamma(1.0 - a)  # GL error of the constant part
    assert rl == pytest.approx(1.692357, abs=1e-6)  # docs/paper.md#rl-and-caputo
    assert caputo == pytest.approx(1.128238, abs=1e-6)
    assert abs(rl - (1 / gamma(0.5) + 1 / gamma(1.5))) <= 1.2 * (lead_t + lead_1)
    assert abs(caputo - 1 / gamma(1.5)) <= 1.2 * lead_t
    assert abs((rl - caputo) - 1.0 / gamma(1.0 - a)) <= 1.2 * lead_1


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("h", [1e-2, 1e-3])
def test_caputo_order_between_one_and_two(kind, h):
    a = 1.7
    f = lambda t: 1.0 + 2.0 * t + t * t  # noqa: E731
    caputo = _at_one(_op(kind, a, h, CAPUTO), f, h)
    exact = 2.0 / gamma(3.0 - a)  # Caputo D^a t^2; the 1 + 2t part is removed
    # GL on t^2 - h t: leading error -(a/2) h D^(a+1) t^2 - h D^a t = -2.7 h / Gamma(0.3)
    predicted = -(a / 2 * 2.0 + 1.0) * h / gamma(2.0 - a)
    assert caputo - exact == pytest.approx(predicted, rel=0.02)
    rl = _at_one(_op(kind, a, h), f, h)
    # RL - Caputo = f(0) t^-a / G(1-a) + f'(0) t^(1-a) / G(2-a); discretely GL[1 + (2 + h) t],
    # whose first-order error is that of GL[1], 2 GL[t] and the extra h GL[t]
    jump = 1.0 / gamma(1.0 - a) + 2.0 / gamma(2.0 - a)
    jump_err = (-a * (1 - a) / 2 / gamma(1 - a) - a / gamma(1 - a) + 1.0 / gamma(2 - a)) * h
    assert rl - caputo - jump == pytest.approx(jump_err, rel=0.02)
    assert abs(jump_err) < 0.015 * jump


@pytest.mark.parametrize("kind", KINDS)
def test_caputo_removes_initial_values_exactly(kind):
    # 0 < a < 1: a constant has zero Caputo derivative; 1 < a < 2: so has a ramp
    op = _op(kind, 0.3, 1e-3, CAPUTO)
    assert max(abs(op.update(np.full(3, 4.2))).max() for _ in range(500)) == 0.0
    op = _op(kind, 1.3, 1e-3, CAPUTO)
    out = [op.update(2.0 + 0.5 * k) for k in range(500)]
    assert max(abs(v) for v in out) < 1e-7
    # for a <= 0 Caputo is RL
    x = np.random.default_rng(3).normal(size=(300, 3))
    a_rl, a_c = _op(kind, -0.7, 1e-3), _op(kind, -0.7, 1e-3, CAPUTO)
    for v in x:
        np.testing.assert_array_equal(a_rl.update(v), a_c.update(v))


# --------------------------------------------------------------------------- short memory


@pytest.mark.parametrize(("a", "window", "rtol"), [(0.3, 1000, 5e-4), (0.3, 5000, 5e-4),
                                                   (0.7, 1000, 1e-3), (0.7, 5000, 1e-3)])
def test_short_memory_error_on_constant(a, window, rtol):
    h, total = 1e-3, 10.0
    op = make_operator(a, h, MemoryKind.SHORT, short_window=window)
    y = math.nan
    for _ in range(round(total / h) + 1):
        y = op.update(1.0)
    error = y - total**-a / gamma(1 - a)
    predicted = ((window * h) ** -a - total**-a) / gamma(1 - a)
    assert error == pytest.approx(predicted, rel=rtol)
    assert error > 0.04  # far from the full-memory value: the window really is short


def test_short_memory_is_gl_with_moved_terminal():
    rng = np.random.default_rng(7)
    x = rng.normal(size=(7000, 3))
    window, a, h = 300, 0.7, 1e-2
    op = GrunwaldLetnikov(a, h, memory=window)
    w = gl_weights(a, window) * h**-a
    for k, v in enumerate(x):
        y = op.update(v)
        if k in (0, 10, 299, 300, 599, 600, 601, 3333, 6999):
            n = min(k + 1, window)
            np.testing.assert_allclose(y, w[:n] @ x[k::-1][:n], rtol=1e-12, atol=1e-12)
    sizes = op.memory_bytes
    for v in x[:1000]:
        op.update(v)
    assert op.memory_bytes == sizes  # fixed buffer


def test_short_memory_refuses_integrals():
    with pytest.raises(ValueError, match="integral"):
        make_operator(-0.7, 1e-3, MemoryKind.SHORT)
    with pytest.raises(ValueError, match="integral"):
        GrunwaldLetnikov(-1.7, 1e-3, memory=100)
    GrunwaldLetnikov(0.0, 1e-3, memory=100)  # identity is fine


# --------------------------------------------------------------------------- full memory


def test_full_memory_matches_direct_convolution_and_grows_by_doubling():
    rng = np.random.default_rng(11)
    x = np.cumsum(rng.normal(size=(5000, 3)), axis=0)
    a, h = -0.7, 1e-3
    op = GrunwaldLetnikov(a, h)
    out = np.array([op.update(v) for v in x])
    w = gl_weights(a, len(x)) * h**-a
    ref = np.stack([np.convolve(w, x[:, i])[: len(x)] for i in range(3)], axis=1)
    np.testing.assert_allclose(out, ref, rtol=1e-11, atol=1e-11 * np.abs(ref).max())
    # buffers double: 1024 -> 8192 rows for 5000 samples (history 3 x 8 B + weight 8 B per row)
    assert op.memory_bytes == 8192 * (3 * 8 + 8)
    assert op.steps == 5000


@pytest.mark.parametrize(("kind", "order", "init"), [
    ("full", 0.7, Initialisation.RL), ("full", 1.7, CAPUTO), ("short", 0.3, CAPUTO),
    ("bounded", 0.7, CAPUTO), ("bounded", 1.7, CAPUTO), ("bounded", -1.7, Initialisation.RL),
    ("bounded", 0.3, Initialisation.RL), ("bounded", 2.0, CAPUTO), ("bounded", -0.7, CAPUTO)])
@pytest.mark.parametrize("count", [1, 5, 130, 2500])
def test_prefill_equals_streaming(kind, order, init, count):
    x = 1.0 + np.cumsum(np.random.default_rng(5).normal(size=(count + 300, 3)), axis=0)

    def build():
        if kind == "bounded":
            return BoundedGrunwaldLetnikov(order, 1e-3, init, exact_window=40, block=16)
        return GrunwaldLetnikov(order, 1e-3, 700 if kind == "short" else None, init)

    streamed, loaded = build(), build()
    for v in x[:count]:
        streamed.update(v)
    loaded._prefill(x[:count])
    assert loaded.steps == count
    for v in x[count:]:
        a, b = loaded.update(v), streamed.update(v)
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * np.abs(b).max())
    assert loaded.memory_bytes == streamed.memory_bytes
    with pytest.raises(ValueError, match="fresh"):
        loaded._prefill(x[:3])


# --------------------------------------------------------------------------- bounded memory


def _mixed_signal(n: int, dt: float) -> np.ndarray:
    rng = np.random.default_rng(2024)
    t = np.arange(n) * dt
    walk = np.cumsum(rng.normal(scale=0.02, size=(n, 3)), axis=0)
    return 1.5 + np.sin(2 * np.pi * 0.3 * t)[:, None] * [1.0, 0.5, -2.0] + walk


@pytest.fixture(scope="module")
def long_signal():
    return _mixed_signal(100_000, 1e-3)


@pytest.mark.parametrize("order", [0.3, 0.7, -0.7, 1.7, -1.7])
def test_bounded_matches_full_gl_on_long_signal(order, long_signal):
    dt, x = 1e-3, long_signal
    w = gl_weights(order, len(x)) * dt**-order
    full = np.stack([fftconvolve(w, x[:, i])[: len(x)] for i in range(3)], axis=1)
    # the FFT reference itself against exact dots at a few steps
    for k in (20_000, len(x) - 1):
        np.testing.assert_allclose(w[: k + 1] @ x[k::-1], full[k], rtol=1e-10,
                                   atol=1e-12 * np.abs(full).max())
    op = BoundedGrunwaldLetnikov(order, dt)
    out = np.empty_like(x)
    for k, v in enumerate(x):
        out[k] = op.update(v)
        if k == 999:
            bytes_1e3 = op.memory_bytes
            shapes_1e3 = [a.shape for a in (op._buf, op._z, op._tail, op._e)]
    rel = np.abs(out - full).max(axis=0) / np.abs(full).max(axis=0)
    assert rel.max() <= 1e-9, rel
    assert op.steps == len(x)
    assert op.memory_bytes == bytes_1e3
    assert [a.shape for a in (op._buf, op._z, op._tail, op._e)] == shapes_1e3
    assert op.memory_bytes < 200_000


@pytest.mark.parametrize("r", [0.3, 0.7, -0.7, 0.95, -0.95])
def test_bounded_tail_weights_over_horizon(r):
    op = BoundedGrunwaldLetnikov(r, 1e-3)  # default horizon 3.6e7 s = 3.6e10 samples
    j = np.unique(np.concatenate([np.arange(1, 3000), np.geomspace(3000, 3.6e10, 400).round()]))
    rel = np.abs(op._tail_weights(j) / _exact_weights(r, j) - 1.0)
    assert rel.max() <= 5e-10
    far = np.geomspace(3.6e10, 3.6e11, 50).round()
    assert np.abs(op._tail_weights(far) / _exact_weights(r, far) - 1.0).max() <= 1e-8


@pytest.mark.parametrize("r", [0.3, -0.7])
def test_bounded_forgets_beyond_horizon(r):
    op = BoundedGrunwaldLetnikov(r, 1e-3, horizon_s=10.0)  # 1e4 samples
    j = np.array([1e3, 1e4, 1e5, 1e7, 1e8, 1e9])
    ratio = op._tail_weights(j) / _exact_weights(r, j)
    np.testing.assert_allclose(ratio[:3], 1.0, atol=1e-7)
    assert np.all(np.diff(ratio[2:]) < 0)  # gradual, monotone forgetting
    assert ratio[-1] < 0.02


@pytest.mark.parametrize(("exact_window", "block"), [(1, 1), (2, 3), (1, 50), (300, 1)])
def test_bounded_tuning_extremes(exact_window, block):
    x = np.cumsum(np.random.default_rng(4).normal(size=(1500, 3)), axis=0)
    for order in (0.7, -0.7, 1.7):
        full = GrunwaldLetnikov(order, 1e-2)
        op = BoundedGrunwaldLetnikov(order, 1e-2, exact_window=exact_window, block=block)
        ref = np.array([full.update(v) for v in x])
        out = np.array([op.update(v) for v in x])
        assert np.abs(out - ref).max() <= 1e-9 * np.abs(ref).max()


def test_bounded_scalar_and_axes_agree_and_reset():
    x = _mixed_signal(3000, 1e-3)
    for order, init in [(0.7, Initialisation.RL), (1.7, CAPUTO), (-1.7, Initialisation.RL),
                        (1.0, CAPUTO), (2.5, CAPUTO), (-0.3, CAPUTO)]:
        axes = BoundedGrunwaldLetnikov(order, 1e-3, init)
        out = np.array([axes.update(v) for v in x])
        assert isinstance(axes.update(x[0]), np.ndarray)
        for i in range(3):
            scalar = BoundedGrunwaldLetnikov(order, 1e-3, init)
            col = [scalar.update(float(v)) for v in x[:, i]]
            assert all(isinstance(v, float) for v in col[:3])
            np.testing.assert_allclose(col, out[:, i], rtol=0,
                                       atol=1e-13 * np.abs(out[:, i]).max())
        axes.reset()
        assert axes.steps == 0
        again = np.array([axes.update(v) for v in x])
        np.testing.assert_array_equal(again, out)


def test_bounded_general_shape_and_no_aliasing():
    x = np.random.default_rng(9).normal(size=(400, 3, 4))
    op = BoundedGrunwaldLetnikov(-0.7, 1e-3)
    ref = GrunwaldLetnikov(-0.7, 1e-3)
    sample = x[0].copy()
    y0 = op.update(sample)
    assert y0.shape == (3, 4)
    kept = y0.copy()
    sample[:] = 1e6  # the operator must have copied the sample
    np.testing.assert_allclose(ref.update(x[0]), y0, rtol=1e-14)
    for v in x[1:]:
        np.testing.assert_allclose(op.update(v), ref.update(v), rtol=1e-10, atol=1e-12)
    np.testing.assert_array_equal(y0, kept)  # outputs are fresh arrays


def test_integer_orders_are_exact_and_cheap():
    x = np.random.default_rng(1).normal(size=(500, 3))
    for order in (0.0, 1.0, 2.0, -1.0, -2.0):
        b, f = BoundedGrunwaldLetnikov(order, 0.01), GrunwaldLetnikov(order, 0.01)
        for v in x:
            np.testing.assert_allclose(b.update(v), f.update(v), rtol=1e-12, atol=1e-9)
        assert b.n_nodes == 0
    op = BoundedGrunwaldLetnikov(0.0, 0.01)
    assert op.update(3.5) == 3.5
    op = BoundedGrunwaldLetnikov(1.0, 0.5)
    assert [op.update(v) for v in (1.0, 2.0, 4.0)] == [2.0, 2.0, 4.0]


# --------------------------------------------------------------------------- factory, errors


def test_make_operator_kinds():
    assert isinstance(make_operator(0.7, 1e-3), BoundedGrunwaldLetnikov)
    assert isinstance(make_operator(0.7, 1e-3, "bounded", "caputo"), BoundedGrunwaldLetnikov)
    full = make_operator(0.7, 1e-3, MemoryKind.FULL)
    assert isinstance(full, GrunwaldLetnikov) and full.memory is None
    short = make_operator(0.7, 1e-3, MemoryKind.SHORT, CAPUTO, short_window=77)
    assert short.memory == 77 and short.initialisation is CAPUTO


@pytest.mark.parametrize("order", [math.nan, math.inf, -math.inf, "x", None])
def test_bad_order(order):
    for build in (lambda: GrunwaldLetnikov(order, 1e-3),
                  lambda: BoundedGrunwaldLetnikov(order, 1e-3),
                  lambda: gl_weights(order, 3)):
        with pytest.raises(ValueError, match="order"):
            build()


@pytest.mark.parametrize("dt", [0.0, -1e-3, math.nan, math.inf])
def test_bad_dt(dt):
    with pytest.raises(ValueError, match="dt"):
        GrunwaldLetnikov(0.5, dt)
    with pytest.raises(ValueError, match="dt"):
        make_operator(0.5, dt)


def test_bad_memory_and_tuning():
    for memory in (0, -5, 2.5, True):
        with pytest.raises(ValueError, match="memory"):
            GrunwaldLetnikov(0.5, 1e-3, memory=memory)
    with pytest.raises(ValueError, match="short_window|memory"):
        make_operator(0.5, 1e-3, MemoryKind.SHORT, short_window=0)
    with pytest.raises(ValueError):
        make_operator(0.5, 1e-3, "forever")
    with pytest.raises(ValueError, match="exact_window"):
        BoundedGrunwaldLetnikov(0.5, 1e-3, exact_window=0)
    with pytest.raises(ValueError, match="block"):
        BoundedGrunwaldLetnikov(0.5, 1e-3, block=0)
    with pytest.raises(ValueError, match="horizon_s"):
        BoundedGrunwaldLetnikov(0.5, 1e-3, horizon_s=-1.0)
    with pytest.raises(ValueError, match="node_step"):
        BoundedGrunwaldLetnikov(0.5, 1e-3, node_step=0.0)
    with pytest.raises(ValueError, match="n must"):
        gl_weights(0.5, -1)


@pytest.mark.parametrize("kind", ["full", "short", "bounded"])
def test_shape_change_is_refused(kind):
    op = make_operator(0.5, 1e-3, MemoryKind(kind))
    op.update(np.zeros(3))
    with pytest.raises(ValueError, match="shape"):
        op.update(np.zeros(2))
    with pytest.raises(ValueError, match="shape"):
        op.update(1.0)
    op.reset()
    with pytest.raises(ValueError, match="shape"):
        op.update(np.zeros((3, 1)))
