"""Comparison metrics of a tracking run (docs/paper.md#metrics), pure numpy/scipy.

The array functions work on any time series, also on logs recorded on a real vessel without
ground truth. :func:`compute_metrics` applies them to a
:class:`~usv_control.analysis.runlog.RunLog` and returns a JSON-serialisable dict (plain
floats, lists and ``None``; non-finite values become ``None``).

Conventions: ``t`` is time [s] of shape (N,); per-axis signals have shape (N, 3) in the order
``x, y, psi`` (errors, NED) or ``X, Y, N`` (body forces [N, N, N m]). The control ``tau[k]`` is
held over ``[t_k, t_k+1)`` (zero-order hold), so its integrals use left rectangles; error
integrals use the trapezoid rule.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import signal

from usv_control.analysis.runlog import RunLog

__all__ = [
    "body_reference_velocity",
    "compute_metrics",
    "control_energy",
    "estimation_error",
    "high_frequency_share",
    "iae",
    "ise",
    "itae",
    "peak_after",
    "rmse",
    "settling_time",
    "steady_window",
    "to_jsonable",
    "total_variation",
]


def _trapezoid(y: np.ndarray, t: np.ndarray) -> np.ndarray | float:
    """Trapezoid integral of ``y`` over ``t`` along axis 0 (numpy 1.x and 2.x)."""
    y = np.asarray(y, dtype=float)
    t = np.asarray(t, dtype=float)
    if t.shape[0] < 2:
        return np.zeros(y.shape[1:]) if y.ndim > 1 else 0.0
    dt = np.diff(t)
    mid = 0.5 * (y[1:] + y[:-1])
    out = np.tensordot(dt, mid, axes=(0, 0))
    return float(out) if np.ndim(out) == 0 else out


def settling_time(t: np.ndarray, err: np.ndarray, band: float) -> float | None:
    """Band settling time ``inf{T': |err(t)| <= band for all t >= T'}`` on the sample grid.

    Args:
        t: Time [s], shape (N,).
        err: Error signal (any unit), shape (N,). Non-finite samples count as outside the band.
        band: Half-width of the band, same unit as ``err``.

    Returns:
        The time [s] of the first sample after which every sample stays inside the band;
        ``t[0]`` if the signal is always inside, ``None`` if the last sample is outside (the
        signal has not settled within the record).
    """
    t = np.asarray(t, dtype=float)
    mag = np.abs(np.asarray(err, dtype=float))
    if mag.ndim != 1 or mag.shape != t.shape:
        raise ValueError(f"err must be 1-D with the shape of t {t.shape}, got {mag.shape}")
    if t.size == 0:
        return None
    outside = ~(mag <= band)  # NaN counts as outside
    if outside[-1]:
        return None
    idx = np.flatnonzero(outside)
    if idx.size == 0:
        return float(t[0])
    return float(t[idx[-1] + 1])


def iae(t: np.ndarray, err: np.ndarray) -> np.ndarray | float:
    """Integral of the absolute error ``∫|e| dt`` (trapezoid) [unit of err · s], per column."""
    return _trapezoid(np.abs(np.asarray(err, dtype=float)), t)


def ise(t: np.ndarray, err: np.ndarray) -> np.ndarray | float:
    """Integral of the squared error ``∫e² dt`` (trapezoid) [unit of err² · s], per column."""
    return _trapezoid(np.square(np.asarray(err, dtype=float)), t)


def itae(t: np.ndarray, err: np.ndarray) -> np.ndarray | float:
    """Time-weighted integral ``∫(t - t0)|e| dt`` (trapezoid) [unit of err · s²], per column.

    The weight is the time since the start of the record, ``t - t[0]``.
    """
    t = np.asarray(t, dtype=float)
    e = np.abs(np.asarray(err, dtype=float))
    w = t - t[0] if t.size else t
    w = w.reshape((-1,) + (1,) * (e.ndim - 1))
    return _trapezoid(w * e, t)


def rmse(x: np.ndarray) -> np.ndarray | float:
    """Root mean square ``sqrt(mean(x²))`` along axis 0 (per column for 2-D input)."""
    x = np.asarray(x, dtype=float)
    if x.shape[0] == 0:
        return np.full(x.shape[1:], np.nan) if x.ndim > 1 else float("nan")
    out = np.sqrt(np.mean(np.square(x), axis=0))
    return float(out) if np.ndim(out) == 0 else out


def steady_window(t: np.ndarray, window_s: float) -> np.ndarray:
    """Boolean mask of the last ``window_s`` seconds, ``t >= t[-1] - window_s``."""
    t = np.asarray(t, dtype=float)
    if t.size == 0:
        return np.zeros(0, dtype=bool)
    return t >= t[-1] - window_s


def peak_after(t: np.ndarray, err: np.ndarray, t0: float | None) -> np.ndarray | float | None:
    """Peak ``max_{t >= t0} |err|`` (per column for 2-D input); ``None`` when ``t0`` is None."""
    if t0 is None:
        return None
    t = np.asarray(t, dtype=float)
    e = np.abs(np.asarray(err, dtype=float))[t >= t0]
    if e.shape[0] == 0:
        return None
    out = np.max(e, axis=0)
    return float(out) if np.ndim(out) == 0 else out


def control_energy(t: np.ndarray, tau: np.ndarray) -> tuple[float, np.ndarray]:
    """Control energy ``∫ τᵀτ dt`` with ``τ`` held over each step (zero-order hold).

    Args:
        t: Time [s], shape (N,).
        tau: Control, shape (N, 3) [N, N, N m].

    Returns:
        ``(total, per_channel)``: ``Σ_k |τ_k|² (t_{k+1} - t_k)`` and the per-channel terms,
        shape (3,) [N² s, N² s, N² m² s]. The last sample, whose hold interval is outside
        the record, is not counted.
    """
    t = np.asarray(t, dtype=float)
    tau = np.asarray(tau, dtype=float)
    if t.size < 2:
        per = np.zeros(tau.shape[1:])
    else:
        per = np.tensordot(np.diff(t), np.square(tau[:-1]), axes=(0, 0))
    return float(np.sum(per)), np.asarray(per, dtype=float)


def total_variation(tau: np.ndarray, t: np.ndarray | None = None,
                    t_from: float | None = None) -> np.ndarray:
    """Total variation ``Σ_k |τ_{k+1} - τ_k|`` per channel (chattering measure, ≈ IADU).

    Args:
        tau: Signal, shape (N, m) or (N,).
        t: Time [s], shape (N,); needed only with ``t_from``.
        t_from: If given, only samples with ``t >= t_from`` [s] are used.

    Returns:
        Total variation per channel, shape (m,) (or a 0-d array for 1-D input), unit of tau.
    """
    tau = np.asarray(tau, dtype=float)
    if t_from is not None:
        if t is None:
            raise ValueError("t is required with t_from")
        tau = tau[np.asarray(t, dtype=float) >= t_from]
    if tau.shape[0] < 2:
        return np.zeros(tau.shape[1:])
    return np.sum(np.abs(np.diff(tau, axis=0)), axis=0)


def high_frequency_share(t: np.ndarray, tau: np.ndarray, f_cut: float = 1.0) -> np.ndarray:
    """Share of the signal power above ``f_cut`` (Welch PSD), per channel.

    The mean of each Welch segment is removed (scipy's ``detrend="constant"``), so the share
    is that of the fluctuating part; a constant channel gives 0.0. Segments are a quarter of
    the record (at least 256 samples, at most the record), so the frequency resolution is
    about ``4 / duration``.

    Args:
        t: Time [s], shape (N,), sampled (approximately) uniformly; the rate is taken from
            the median step.
        tau: Signal, shape (N, m) or (N,).
        f_cut: Cut-off frequency [Hz].

    Returns:
        ``P(f > f_cut) / P(all f)`` per channel in [0, 1], shape (m,) (NaN for a channel with
        non-finite samples or a record too short to estimate a spectrum).
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(tau, dtype=float)
    one_d = x.ndim == 1
    x = x.reshape(x.shape[0], -1)
    out = np.full(x.shape[1], np.nan)
    n = x.shape[0]
    if n < 4:
        return out[0] if one_d else out
    dt = float(np.median(np.diff(t)))
    if not dt > 0:
        return out[0] if one_d else out
    fs = 1.0 / dt
    nperseg = min(n, max(256, n // 4))
    for j in range(x.shape[1]):
        col = x[:, j]
        if not np.all(np.isfinite(col)):
            continue
        if np.ptp(col) <= 1e-12 * max(1.0, float(np.max(np.abs(col)))):
            out[j] = 0.0
            continue
        f, pxx = signal.welch(col, fs=fs, nperseg=nperseg)
        total = float(np.sum(pxx))
        out[j] = float(np.sum(pxx[f > f_cut]) / total) if total > 0 else 0.0
    return out[0] if one_d else out


def estimation_error(f_hat: np.ndarray, f_u: np.ndarray,
                     mask: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """RMSE and maximum absolute error of an uncertainty estimate, per axis.

    Args:
        f_hat: Estimate, shape (N, 3) [m/s², m/s², rad/s²].
        f_u: True value, same shape and units.
        mask: Optional boolean mask of the samples to use, shape (N,). Rows with a
            non-finite value on an axis are ignored on that axis.

    Returns:
        ``(rmse, max_abs)``, each of shape (3,) (NaN on an axis with no valid sample).
    """
    d = np.asarray(f_hat, dtype=float) - np.asarray(f_u, dtype=float)
    if mask is not None:
        d = d[np.asarray(mask, dtype=bool)]
    d = d.reshape(d.shape[0], -1)
    r = np.full(d.shape[1], np.nan)
    m = np.full(d.shape[1], np.nan)
    for j in range(d.shape[1]):
        col = d[:, j][np.isfinite(d[:, j])]
        if col.size:
            r[j] = float(np.sqrt(np.mean(col**2)))
            m[j] = float(np.max(np.abs(col)))
    return r, m


def body_reference_velocity(x_r: np.ndarray, x_r_dot: np.ndarray) -> np.ndarray:
    """Reference body velocity ``ν_r = R(ψ_r)ᵀ ẋ_r`` (world → body with the reference heading).

    Vectorised form of ``usv_sim.kinematics.rotation(psi_r).T @ x_r_dot`` row by row.

    Args:
        x_r: Reference pose (NED), shape (N, 3) [m, m, rad].
        x_r_dot: Reference world rate, shape (N, 3) [m/s, m/s, rad/s].

    Returns:
        ``[u_r, v_r, r_r]`` (body FRD), shape (N, 3) [m/s, m/s, rad/s].
    """
    psi = np.asarray(x_r, dtype=float)[:, 2]
    xd = np.asarray(x_r_dot, dtype=float)
    c, s = np.cos(psi), np.sin(psi)
    return np.column_stack((c * xd[:, 0] + s * xd[:, 1], -s * xd[:, 0] + c * xd[:, 1], xd[:, 2]))


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays to plain Python, non-finite floats to ``None``."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    return obj


def compute_metrics(log: RunLog, position_band: float = 0.01, heading_band: float = 0.01,
                    steady_window_s: float = 10.0, f_cut: float = 1.0) -> dict:
    """All comparison metrics (docs/paper.md#metrics) for one run.

    Args:
        log: The run.
        position_band: Settling band of the planar error norm and of ``e_x``, ``e_y`` [m].
        heading_band: Settling band of ``e_psi`` [rad].
        steady_window_s: Length of the final window for the steady-state RMSEs [s].
        f_cut: Cut-off of the high-frequency share of ``tau`` [Hz].

    Returns:
        A JSON-serialisable dict (plain floats/lists/None). Keys and units:

        * ``settling_time_s``: max of the position and heading settling times [s] (None if
          either never settles); ``settling_time_position_s`` (``||e_xy||`` into
          ``position_band``), ``settling_time_heading_s``; ``settling_time_axes_s`` [3];
          ``settling_time_2pct_axes_s`` [3] (band 2 % of ``|e_i(0)|``, None where
          ``e_i(0) = 0`` or never settled).
        * ``rmse_position_m`` (RMS of ``||e_xy||``), ``rmse_heading_rad``, ``rmse_axes`` [3]:
          over the last ``steady_window_s``.
        * ``peak_error_after_settling`` [3]: ``max |e_i|`` after the axis' own settling time
          (≤ the band by construction; None where not settled).
        * ``iae_position`` [m s], ``iae_axes``, ``ise_axes``, ``itae_axes`` [3] over the record.
        * ``max_abs_tau`` [3], ``tau_total_variation`` [3], ``tau_total_variation_after_5s``
          [3] (samples with ``t >= t0 + 5 s``), ``tau_hf_share`` [3] (power share above
          ``f_cut``), ``control_energy`` and ``control_energy_axes`` [3].
        * ``velocity_rmse`` [3]: RMS of ``ν - R(ψ_r)ᵀ ẋ_r`` over the last window
          [m/s, m/s, rad/s].
        * Only with an estimate and ground truth: ``estimation_rmse``, ``estimation_max_abs``
          and ``estimation_rmse_relative`` (RMSE / RMS(f_u)), each [3], over the last window.
        * ``duration_s``, ``samples``, ``position_band_m``, ``heading_band_rad``,
          ``steady_window_s``, ``f_cut_hz``.
    """
    t = log.t
    e = log.error
    n = len(log)
    if n == 0:
        raise ValueError("empty RunLog")
    e_xy = np.hypot(e[:, 0], e[:, 1])
    e_psi = np.abs(e[:, 2])

    ts_pos = settling_time(t, e_xy, position_band)
    ts_psi = settling_time(t, e_psi, heading_band)
    ts = None if ts_pos is None or ts_psi is None else max(ts_pos, ts_psi)
    bands = (position_band, position_band, heading_band)
    ts_axes = [settling_time(t, e[:, i], bands[i]) for i in range(3)]
    ts_2pct = []
    for i in range(3):
        e0 = abs(float(e[0, i]))
        ts_2pct.append(settling_time(t, e[:, i], 0.02 * e0) if e0 > 0 and math.isfinite(e0)
                       else None)
    peak = [peak_after(t, e[:, i], ts_axes[i]) for i in range(3)]

    w = steady_window(t, steady_window_s)
    tau = log.tau
    energy, energy_axes = control_energy(t, tau)
    nu_r = body_reference_velocity(log.x_r, log.x_r_dot)

    out: dict[str, Any] = {
        "settling_time_s": ts,
        "settling_time_position_s": ts_pos,
        "settling_time_heading_s": ts_psi,
        "settling_time_axes_s": ts_axes,
        "settling_time_2pct_axes_s": ts_2pct,
        "rmse_position_m": rmse(e_xy[w]),
        "rmse_heading_rad": rmse(e[w, 2]),
        "rmse_axes": rmse(e[w]),
        "peak_error_after_settling": peak,
        "iae_position": iae(t, e_xy),
        "iae_axes": iae(t, e),
        "ise_axes": ise(t, e),
        "itae_axes": itae(t, e),
        "max_abs_tau": np.max(np.abs(tau), axis=0),
        "tau_total_variation": total_variation(tau),
        "tau_total_variation_after_5s": total_variation(tau, t, t_from=float(t[0]) + 5.0),
        "tau_hf_share": high_frequency_share(t, tau, f_cut),
        "control_energy": energy,
        "control_energy_axes": energy_axes,
        "velocity_rmse": rmse((log.nu - nu_r)[w]),
    }
    if log.has_estimate and log.has_ground_truth:
        est_rmse, est_max = estimation_error(log.f_hat, log.f_u, w)
        fu_w = log.f_u[w]
        ref = np.array([rmse(fu_w[:, i][np.isfinite(fu_w[:, i])]) if np.isfinite(fu_w[:, i]).any()
                        else np.nan for i in range(3)])
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = np.where(ref > 0, est_rmse / ref, np.nan)
        out["estimation_rmse"] = est_rmse
        out["estimation_max_abs"] = est_max
        out["estimation_rmse_relative"] = rel
    out.update({
        "duration_s": float(t[-1] - t[0]),
        "samples": n,
        "position_band_m": position_band,
        "heading_band_rad": heading_band,
        "steady_window_s": steady_window_s,
        "f_cut_hz": f_cut,
    })
    return to_jsonable(out)
