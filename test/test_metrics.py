"""Closed-form checks of usv_control.analysis.metrics."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from usv_control.analysis.metrics import (
    body_reference_velocity,
    compute_metrics,
    control_energy,
    estimation_error,
    high_frequency_share,
    iae,
    ise,
    itae,
    peak_after,
    rmse,
    settling_time,
    steady_window,
    to_jsonable,
    total_variation,
)
from usv_control.analysis.runlog import RunLog
from usv_sim.kinematics import rotation

H = 1e-3


def _grid(T: float, h: float = H) -> np.ndarray:
    return np.linspace(0.0, T, int(round(T / h)) + 1)


def _circle_log(name: str = "run", T: float = 30.0, h: float = 1e-2, *,
                transpose_bug: bool = False, estimate: bool = False, truth: bool = False,
                nan_series: tuple[str, ...] = ()) -> RunLog:
    """Vessel exactly on a rotating circular reference (nu = R(psi_r)^T x_r_dot)."""
    t = _grid(T, h)
    n = t.size
    w, rc = 0.1, 2.0
    th = w * t
    x_r = np.column_stack((0.1 + rc * np.sin(th), 0.1 + rc * (1 - np.cos(th)), th))
    x_r_dot = np.column_stack((rc * w * np.cos(th), rc * w * np.sin(th), np.full(n, w)))
    x_r_ddot = np.column_stack((-rc * w**2 * np.sin(th), rc * w**2 * np.cos(th), np.zeros(n)))
    rows = []
    for k in range(n):
        r = rotation(th[k])
        rows.append((r if transpose_bug else r.T) @ x_r_dot[k])
    nu = np.array(rows)
    err = 0.1 * np.exp(-t)[:, None] * np.array([[-1.0, -1.0, 0.5]])
    eta = x_r + err
    tau = np.column_stack((np.sin(t), 2.0 + 0 * t, np.cos(3 * t)))
    nan = np.full((n, 3), np.nan)
    f_u = np.column_stack((np.sin(0.2 * t), np.cos(0.4 * t), 1 + 0.4 * np.sin(0.1 * t)))
    f_hat = f_u + 0.01 if estimate else nan
    log = RunLog(name=name, t=t, eta=eta, nu=nu, x_r=x_r, x_r_dot=x_r_dot, x_r_ddot=x_r_ddot,
                 tau=tau, error=err, surface=nan, f_hat=f_hat, f_u=f_u if truth else nan,
                 delta=nan)
    for key in nan_series:
        setattr(log, key, np.full((n, 3), np.nan))
    return log


# --- settling time -------------------------------------------------------------------------

def test_settling_time_exponential_is_ln100():
    t = _grid(10.0)
    ts = settling_time(t, np.exp(-t), 0.01)
    assert ts is not None
    assert abs(ts - math.log(100.0)) <= H + 1e-12


def test_settling_time_uses_last_exit_not_first_entry():
    t = _grid(10.0)
    err = np.exp(-t)
    err[(t > 6.0) & (t < 6.5)] = 0.05  # a late excursion out of the band
    ts = settling_time(t, err, 0.01)
    assert ts == pytest.approx(6.5, abs=2 * H)


def test_settling_time_never_and_always():
    t = _grid(5.0)
    assert settling_time(t, 1.0 - np.exp(-t), 0.01) is None  # ends outside
    grow = 0.001 * np.exp(t)  # inside at the start, outside at the end
    assert settling_time(t, grow, 0.01) is None
    assert settling_time(t, 0.001 * np.ones_like(t), 0.01) == t[0]
    assert settling_time(t + 3.0, np.zeros_like(t), 0.01) == 3.0
    neg = -np.exp(-t)  # the band is on |err|
    assert settling_time(t, neg, 0.01) == pytest.approx(math.log(100.0), abs=H)


def test_settling_time_nan_counts_outside():
    t = _grid(5.0)
    err = np.zeros_like(t)
    err[-1] = np.nan
    assert settling_time(t, err, 0.01) is None


# --- integrals -----------------------------------------------------------------------------

@pytest.mark.parametrize("T", [1.0, 5.0])
def test_iae_ise_itae_of_exponential(T):
    t = _grid(T)
    e = np.exp(-t)
    assert iae(t, e) == pytest.approx(1 - math.exp(-T), rel=1e-6)
    assert iae(t, -e) == pytest.approx(1 - math.exp(-T), rel=1e-6)
    assert ise(t, e) == pytest.approx((1 - math.exp(-2 * T)) / 2, rel=1e-6)
    assert itae(t, e) == pytest.approx(1 - (1 + T) * math.exp(-T), rel=1e-6)


def test_integrals_per_column_and_itae_weight_from_start():
    t = _grid(3.0)
    e = np.column_stack((np.exp(-t), 2 * np.exp(-t), np.zeros_like(t)))
    np.testing.assert_allclose(iae(t, e), [1 - math.exp(-3), 2 * (1 - math.exp(-3)), 0],
                               rtol=1e-6)
    # ITAE weights by time since the start of the record, not absolute time
    assert itae(t + 100.0, np.exp(-t)) == pytest.approx(1 - 4 * math.exp(-3), rel=1e-6)


def test_rmse_and_steady_window():
    t = _grid(20.0, 0.1)
    mask = steady_window(t, 10.0)
    assert t[mask].min() == pytest.approx(10.0)
    assert mask.sum() == 101
    x = np.sin(2 * np.pi * _grid(1.0, 1e-4))[:-1]
    assert rmse(x) == pytest.approx(1 / math.sqrt(2), rel=1e-6)
    assert rmse(-3.0 * np.ones(7)) == pytest.approx(3.0)
    np.testing.assert_allclose(rmse(np.array([[3.0, -4.0], [3.0, 4.0]])), [3.0, 4.0])


def test_peak_after():
    t = _grid(5.0)
    e = np.exp(-t) * np.cos(10 * t)
    assert peak_after(t, e, 2.0) == pytest.approx(np.max(np.abs(e[t >= 2.0])))
    assert peak_after(t, e, 2.0) < math.exp(-2.0) + 1e-12
    assert peak_after(t, e, None) is None


def test_control_energy_zero_order_hold():
    t = _grid(4.0)
    tau = np.column_stack((2.0 * np.ones_like(t), np.zeros_like(t), -np.ones_like(t)))
    total, per = control_energy(t, tau)
    np.testing.assert_allclose(per, [16.0, 0.0, 4.0], rtol=1e-9)
    assert total == pytest.approx(20.0)
    # a step at the last sample is held outside the record: not counted
    tau[-1] = 100.0
    assert control_energy(t, tau)[0] == pytest.approx(20.0)
    # sine: ∫ sin² over whole periods = T/2
    t2 = _grid(2 * np.pi * 3, 1e-4)
    s = np.sin(t2)[:, None] * np.ones((1, 3))
    assert control_energy(t2, s)[1][0] == pytest.approx(3 * np.pi, rel=1e-3)


# --- chattering ----------------------------------------------------------------------------

def test_total_variation_sine_whole_periods():
    A, f, periods = 1.7, 0.5, 6
    t = _grid(periods / f)
    tau = np.column_stack((A * np.sin(2 * np.pi * f * t), A * np.cos(2 * np.pi * f * t),
                           np.ones_like(t)))
    tv = total_variation(tau)
    np.testing.assert_allclose(tv[:2], 4 * A * periods, rtol=1e-6)
    assert tv[2] == 0.0
    # only the second half: half the periods
    tv_half = total_variation(tau, t, t_from=0.5 * t[-1])
    np.testing.assert_allclose(tv_half[:2], 2 * A * periods, rtol=1e-3)
    with pytest.raises(ValueError):
        total_variation(tau, t_from=1.0)


def test_high_frequency_share():
    t = _grid(60.0)
    low = np.sin(2 * np.pi * 0.2 * t)
    high = np.sin(2 * np.pi * 5.0 * t)
    tau = np.column_stack((low + high, low, 3.0 * np.ones_like(t)))
    share = high_frequency_share(t, tau, f_cut=1.0)
    assert share[0] == pytest.approx(0.5, abs=0.02)
    assert share[1] == pytest.approx(0.0, abs=0.01)
    assert share[2] == 0.0
    # only high frequency: ≈ 1; unequal amplitudes: power ratio 4 / (1 + 4)
    assert high_frequency_share(t, high, 1.0) == pytest.approx(1.0, abs=0.01)
    assert high_frequency_share(t, low + 2 * high, 1.0) == pytest.approx(0.8, abs=0.02)
    # a lower cut moves the 5 Hz line only when it is above 5 Hz
    assert high_frequency_share(t, low + high, 6.0) == pytest.approx(0.0, abs=0.01)


def test_estimation_error():
    n = 100
    f_u = np.zeros((n, 3))
    f_hat = np.column_stack((np.full(n, 0.1), np.linspace(-1, 1, n), np.zeros(n)))
    f_hat[0, 2] = 5.0
    mask = np.ones(n, dtype=bool)
    mask[0] = False
    r, m = estimation_error(f_hat, f_u, mask)
    assert r[0] == pytest.approx(0.1)
    assert m[1] == pytest.approx(1.0)
    assert r[2] == 0.0 and m[2] == 0.0  # the outlier is masked out
    f_hat[5, 0] = np.nan  # non-finite rows are ignored per axis
    r2, _ = estimation_error(f_hat, f_u)
    assert r2[0] == pytest.approx(0.1)


def test_body_reference_velocity_matches_rotation():
    rng = np.random.default_rng(1)
    x_r = rng.normal(size=(20, 3)) * 3
    xd = rng.normal(size=(20, 3))
    expected = np.array([rotation(x_r[k, 2]).T @ xd[k] for k in range(20)])
    np.testing.assert_allclose(body_reference_velocity(x_r, xd), expected, atol=1e-12)


# --- compute_metrics -----------------------------------------------------------------------

def test_compute_metrics_keys_and_values():
    log = _circle_log()
    m = compute_metrics(log)
    for key in ("settling_time_s", "settling_time_position_s", "settling_time_heading_s",
                "settling_time_axes_s", "rmse_position_m", "rmse_heading_rad", "rmse_axes",
                "peak_error_after_settling", "iae_position", "iae_axes", "ise_axes",
                "itae_axes", "max_abs_tau", "tau_total_variation",
                "tau_total_variation_after_5s", "tau_hf_share", "control_energy",
                "control_energy_axes", "velocity_rmse", "duration_s", "samples"):
        assert key in m, key
    for key in ("settling_time_axes_s", "rmse_axes", "peak_error_after_settling", "iae_axes",
                "ise_axes", "itae_axes", "max_abs_tau", "tau_total_variation",
                "tau_total_variation_after_5s", "tau_hf_share", "control_energy_axes",
                "velocity_rmse"):
        assert isinstance(m[key], list) and len(m[key]) == 3, key
    # e_xy = 0.1*sqrt(2)*exp(-t) -> settles at ln(10*sqrt(2)); e_psi = 0.05 exp(-t) -> ln 5
    assert m["settling_time_position_s"] == pytest.approx(math.log(10 * math.sqrt(2)), abs=0.01)
    assert m["settling_time_heading_s"] == pytest.approx(math.log(5.0), abs=0.01)
    assert m["settling_time_s"] == m["settling_time_position_s"]
    np.testing.assert_allclose(m["settling_time_axes_s"],
                               [math.log(10), math.log(10), math.log(5)], atol=0.01)
    assert m["iae_position"] == pytest.approx(0.1 * math.sqrt(2) * (1 - math.exp(-30)),
                                              rel=1e-3)
    np.testing.assert_allclose(m["max_abs_tau"], [1.0, 2.0, 1.0], atol=1e-3)
    assert m["duration_s"] == pytest.approx(30.0)
    assert m["samples"] == len(log)
    assert all(isinstance(v, float) for v in m["rmse_axes"])
    assert m["rmse_position_m"] < 1e-9
    assert m["control_energy"] == pytest.approx(sum(m["control_energy_axes"]))
    assert m["tau_hf_share"][1] == 0.0
    assert all(p is not None and p <= 0.01 for p in m["peak_error_after_settling"])


def test_compute_metrics_settling_none_when_heading_never_settles():
    log = _circle_log()
    log.error[:, 2] = 0.5
    m = compute_metrics(log)
    assert m["settling_time_heading_s"] is None
    assert m["settling_time_position_s"] is not None
    assert m["settling_time_s"] is None
    assert m["peak_error_after_settling"][2] is None
    assert m["peak_error_after_settling"][0] is not None


def test_velocity_rmse_uses_transpose_with_reference_heading():
    good = compute_metrics(_circle_log())
    assert max(good["velocity_rmse"]) < 1e-12
    bad = compute_metrics(_circle_log(transpose_bug=True))
    assert bad["velocity_rmse"][0] > 0.05 or bad["velocity_rmse"][1] > 0.05


def test_estimation_keys_only_with_estimate_and_truth():
    keys = ("estimation_rmse", "estimation_max_abs", "estimation_rmse_relative")
    for kwargs in ({}, {"estimate": True}, {"truth": True}):
        m = compute_metrics(_circle_log(**kwargs))
        assert not any(k in m for k in keys), kwargs
    m = compute_metrics(_circle_log(estimate=True, truth=True))
    np.testing.assert_allclose(m["estimation_rmse"], 0.01, rtol=1e-9)
    np.testing.assert_allclose(m["estimation_max_abs"], 0.01, rtol=1e-9)
    log = _circle_log(estimate=True, truth=True)
    w = log.t >= log.t[-1] - 10.0
    rms_fu = np.sqrt(np.mean(log.f_u[w] ** 2, axis=0))
    np.testing.assert_allclose(m["estimation_rmse_relative"], 0.01 / rms_fu, rtol=1e-9)


def test_compute_metrics_is_strict_json():
    log = _circle_log(estimate=True, truth=True)
    log.f_u[:, 1] = 0.0  # RMS(f_u) = 0 -> relative error undefined -> None, not NaN/inf
    log.tau[3, 0] = np.nan  # HF share of a channel with NaN -> None
    log.error[:, 2] = 1.0  # never settles
    m = compute_metrics(log)
    text = json.dumps(m, allow_nan=False)
    assert json.loads(text) == m
    assert m["estimation_rmse_relative"][1] is None
    assert m["tau_hf_share"][0] is None
    assert m["settling_time_s"] is None

    def walk(x):
        if isinstance(x, dict):
            for v in x.values():
                walk(v)
        elif isinstance(x, list):
            for v in x:
                walk(v)
        else:
            assert x is None or type(x) in (float, int, bool, str), type(x)

    walk(m)


def test_to_jsonable():
    out = to_jsonable({"a": np.float64(np.inf), "b": np.arange(3), "c": (np.nan, 1.5),
                       "d": np.bool_(True), "e": None})
    assert out == {"a": None, "b": [0, 1, 2], "c": [None, 1.5], "d": True, "e": None}
    assert type(out["b"][0]) is int
