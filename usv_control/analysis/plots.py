"""Comparison figures of several runs (the paper's Figures 2–7), headless.

Uses :class:`matplotlib.figure.Figure` with the Agg canvas directly (no pyplot, no global
state), so it runs without a display and from threads. Long records are decimated per line
with a min/max envelope (spikes and chattering survive), with half of the point budget spent
on the first seconds so the transient stays dense.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from usv_control.analysis.metrics import body_reference_velocity
from usv_control.analysis.runlog import RunLog

__all__ = ["decimate", "new_figure", "plot_decimated", "plot_runs", "save_figure"]

DPI = 120
MAX_POINTS = 5000
DENSE_S = 10.0
ZOOM_S = 10.0
_COLORS = ("tab:blue", "tab:red", "tab:green", "tab:orange", "tab:purple", "tab:brown",
           "tab:pink", "tab:olive", "tab:cyan", "tab:gray")
_REF = {"color": "black", "linestyle": "--", "linewidth": 1.0, "zorder": 3}


def _minmax_indices(y: np.ndarray, start: int, stop: int, budget: int) -> np.ndarray:
    """Indices in ``[start, stop)`` keeping the min and max of ``y`` in ``budget // 2`` buckets."""
    m = stop - start
    if m <= budget:
        return np.arange(start, stop)
    nb = max(1, budget // 2)
    size = -(-m // nb)
    pad = nb * size - m
    seg = np.concatenate((y[start:stop], np.full(pad, np.nan)))
    seg = seg.reshape(nb, size)
    finite = np.isfinite(seg)
    lo = np.argmin(np.where(finite, seg, np.inf), axis=1)
    hi = np.argmax(np.where(finite, seg, -np.inf), axis=1)
    base = start + np.arange(nb) * size
    idx = np.concatenate((base + lo, base + hi, [start, stop - 1]))
    idx = idx[idx < stop]
    return np.unique(idx)


def decimate(t: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS,
             dense_s: float = DENSE_S) -> tuple[np.ndarray, np.ndarray]:
    """Reduce a line to at most about ``max_points`` points for plotting.

    Args:
        t: Time [s], shape (N,).
        y: Values, shape (N,).
        max_points: Point budget of the whole line.
        dense_s: The first ``dense_s`` seconds get half of the budget.

    Returns:
        ``(t_dec, y_dec)``: a sorted subset of the samples keeping each bucket's min and max.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    n = t.shape[0]
    if n <= max_points:
        return t, y
    split = int(np.searchsorted(t, t[0] + dense_s))
    split = min(max(split, 1), n - 1)
    half = max_points // 2
    idx = np.concatenate((_minmax_indices(y, 0, split, half), _minmax_indices(y, split, n, half)))
    return t[idx], y[idx]


def _robust_limits(values: Sequence[np.ndarray], q: float = 0.5,
                   factor: float = 3.0) -> tuple[tuple[float, float] | None, float]:
    """Percentile y-limits when outliers would squash the plot.

    Returns:
        ``(limits, peak)``: ``limits`` is ``None`` if the full range is fine (less than
        ``factor`` times the ``q``..``100-q`` percentile range), else the padded percentile
        range; ``peak`` is the largest absolute value.
    """
    data = np.concatenate([np.asarray(v, dtype=float).ravel() for v in values]) if values else \
        np.zeros(0)
    data = data[np.isfinite(data)]
    if data.size == 0:
        return None, 0.0
    lo, hi = np.percentile(data, [q, 100.0 - q])
    full_lo, full_hi = float(np.min(data)), float(np.max(data))
    peak = max(abs(full_lo), abs(full_hi))
    span = hi - lo
    if span <= 0:
        span = max(abs(hi), 1e-9)
    if (full_hi - full_lo) <= factor * span:
        return None, peak
    pad = 0.15 * span
    return (float(lo - pad), float(hi + pad)), peak


def new_figure(rows: int, cols: int = 1, height: float = 2.4,
               width: float = 9.0) -> tuple[Figure, np.ndarray]:
    """An Agg figure of ``rows`` x ``cols`` axes (``height`` [in] a row, ``width`` [in])."""
    fig = Figure(figsize=(width, height * rows + 0.6), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False)
    return fig, axes


def save_figure(fig: Figure, path: Path, dpi: int = DPI) -> Path:
    """Write ``fig`` to ``path`` at ``dpi`` (the run figures' by default); returns ``path``."""
    fig.savefig(path, dpi=dpi)
    return path


def _finish_stack(fig: Figure, axes, labels: Sequence[str], title: str, path: Path) -> Path:
    """Label and grid a 3-row stack of time plots, legend on top, title, then save."""
    for i in range(3):
        axes[i, 0].set_ylabel(labels[i])
        axes[i, 0].grid(True, alpha=0.3)
    axes[0, 0].legend(loc="best", fontsize=8)
    axes[2, 0].set_xlabel("t [s]")
    fig.suptitle(title)
    return save_figure(fig, path)


def plot_decimated(ax, t: np.ndarray, y: np.ndarray, **kwargs) -> None:
    """``ax.plot`` of ``y`` over ``t``, decimated for long logs (:func:`decimate`)."""
    td, yd = decimate(t, y)
    ax.plot(td, yd, **kwargs)


def _same_reference(a: RunLog, b: RunLog) -> bool:
    return a.t.shape == b.t.shape and np.allclose(a.x_r, b.x_r, equal_nan=True)


def _references(logs: Sequence[RunLog]) -> list[int]:
    """Indices of the logs whose reference differs from all earlier ones."""
    keep: list[int] = []
    for i, log in enumerate(logs):
        if not any(_same_reference(logs[j], log) for j in keep):
            keep.append(i)
    return keep


def _heading_display(log: RunLog) -> np.ndarray:
    """Unwrapped measured heading shifted by 2πk to start next to the reference [rad]."""
    psi = np.unwrap(np.nan_to_num(log.eta[:, 2]))
    if len(log) and np.isfinite(log.x_r[0, 2]):
        psi = psi + 2.0 * np.pi * np.round((log.x_r[0, 2] - psi[0]) / (2.0 * np.pi))
    return psi


def _ref_label(logs: Sequence[RunLog], i: int, n_refs: int) -> str:
    return "reference" if n_refs == 1 else f"reference ({logs[i].name})"


def _plane_indices(t: np.ndarray, max_points: int = MAX_POINTS,
                   dense_s: float = DENSE_S) -> np.ndarray:
    """Strided sample indices for a planar path: half the budget on the first ``dense_s``."""
    n = t.shape[0]
    if n <= max_points:
        return np.arange(n)
    split = int(np.searchsorted(t, t[0] + dense_s))
    half = max_points // 2
    dense = np.arange(0, split, max(1, -(-split // half)))
    rest = np.arange(split, n, max(1, -(-(n - split) // half)))
    return np.unique(np.concatenate((dense, rest, [n - 1])))


def _trajectory(logs: Sequence[RunLog], path: Path) -> Path:
    fig = Figure(figsize=(7.5, 7.0), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    refs = _references(logs)
    for i in refs:
        log = logs[i]
        idx = _plane_indices(log.t)
        ax.plot(log.x_r[idx, 1], log.x_r[idx, 0], label=_ref_label(logs, i, len(refs)), **_REF)
        ax.plot(log.x_r[0, 1], log.x_r[0, 0], marker="x", color="black", linestyle="none")
    for k, log in enumerate(logs):
        color = _COLORS[k % len(_COLORS)]
        idx = _plane_indices(log.t)
        ax.plot(log.eta[idx, 1], log.eta[idx, 0], color=color, linewidth=1.2, label=log.name)
        ax.plot(log.eta[0, 1], log.eta[0, 0], marker="o", color=color, linestyle="none",
                markersize=6)
    ax.plot([], [], marker="o", color="gray", linestyle="none", label="start (vessel)")
    ax.plot([], [], marker="x", color="black", linestyle="none", label="start (reference)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("East [m]")
    ax.set_ylabel("North [m]")
    ax.set_title("Trajectory in the plane (world NED frame, East right, North up)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return save_figure(fig, path)


def _tracking(logs: Sequence[RunLog], path: Path) -> Path:
    fig, axes = new_figure(3)
    labels = ("x (North) [m]", "y (East) [m]", "ψ [rad]")
    refs = _references(logs)
    for k, log in enumerate(logs):
        color = _COLORS[k % len(_COLORS)]
        series = (log.eta[:, 0], log.eta[:, 1], _heading_display(log))
        for i in range(3):
            plot_decimated(axes[i, 0], log.t, series[i], color=color, linewidth=1.1, label=log.name)
    for j in refs:
        for i in range(3):
            plot_decimated(axes[i, 0], logs[j].t, logs[j].x_r[:, i],
                       label=_ref_label(logs, j, len(refs)), **_REF)
    return _finish_stack(fig, axes, labels,
                         "Pose tracking x, y, ψ vs reference (world NED frame)", path)


def _errors(logs: Sequence[RunLog], path: Path) -> Path:
    fig = Figure(figsize=(12.0, 10.5), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    gs = fig.add_gridspec(4, 2, width_ratios=(2.0, 1.0))
    labels = ("e_x [m]", "e_y [m]", "e_ψ [rad]")
    full = [fig.add_subplot(gs[i, 0]) for i in range(3)]
    zoom = [fig.add_subplot(gs[i, 1]) for i in range(3)]
    log_xy = fig.add_subplot(gs[3, 0])
    log_psi = fig.add_subplot(gs[3, 1])
    for k, log in enumerate(logs):
        color = _COLORS[k % len(_COLORS)]
        t = log.t
        z = t <= t[0] + ZOOM_S if len(log) else np.zeros(0, dtype=bool)
        for i in range(3):
            plot_decimated(full[i], t, log.error[:, i], color=color, linewidth=1.0, label=log.name)
            plot_decimated(zoom[i], t[z], log.error[z, i], color=color, linewidth=1.0)
        e_xy = np.hypot(log.error[:, 0], log.error[:, 1])
        floor = 1e-12
        plot_decimated(log_xy, t, np.maximum(e_xy, floor), color=color, linewidth=1.0,
                       label=log.name)
        plot_decimated(log_psi, t, np.maximum(np.abs(log.error[:, 2]), floor), color=color,
                       linewidth=1.0)
    for i in range(3):
        for ax in (full[i], zoom[i]):
            ax.axhline(0.0, color="black", linewidth=0.6)
            ax.grid(True, alpha=0.3)
        full[i].set_ylabel(labels[i])
    zoom[0].set_title(f"zoom: first {ZOOM_S:g} s")
    full[0].set_title("full run")
    full[0].legend(loc="best", fontsize=8)
    for ax, name in ((log_xy, "‖e_xy‖ [m]"), (log_psi, "|e_ψ| [rad]")):
        ax.set_yscale("log")
        ax.axhline(0.01, color="black", linestyle=":", linewidth=0.8, label="band 0.01")
        ax.set_ylabel(name)
        ax.set_xlabel("t [s]")
        ax.grid(True, which="both", alpha=0.3)
    log_xy.legend(loc="best", fontsize=8)
    fig.suptitle("Tracking errors e = η − x_r (world NED frame, heading wrapped) [m, m, rad]")
    return save_figure(fig, path)


def _velocities(logs: Sequence[RunLog], path: Path) -> Path:
    fig, axes = new_figure(3)
    labels = ("u (surge) [m/s]", "v (sway) [m/s]", "r (yaw rate) [rad/s]")
    refs = _references(logs)
    for k, log in enumerate(logs):
        color = _COLORS[k % len(_COLORS)]
        for i in range(3):
            plot_decimated(axes[i, 0], log.t, log.nu[:, i], color=color, linewidth=1.1,
                       label=log.name)
    for j in refs:
        nu_r = body_reference_velocity(logs[j].x_r, logs[j].x_r_dot)
        label = "ν_r = R(ψ_r)ᵀ ẋ_r" + ("" if len(refs) == 1 else f" ({logs[j].name})")
        for i in range(3):
            plot_decimated(axes[i, 0], logs[j].t, nu_r[:, i], label=label, **_REF)
    return _finish_stack(fig, axes, labels,
                         "Body velocities u, v, r vs reference (body FRD frame)", path)


def _control(logs: Sequence[RunLog], path: Path) -> Path:
    fig, axes = new_figure(3)
    labels = ("τ_X [N]", "τ_Y [N]", "τ_N [N·m]")
    clipped = []
    for i in range(3):
        ax = axes[i, 0]
        for k, log in enumerate(logs):
            plot_decimated(ax, log.t, log.tau[:, i], color=_COLORS[k % len(_COLORS)], linewidth=0.9,
                       label=log.name)
        limits, peak = _robust_limits([log.tau[:, i] for log in logs])
        if limits is not None:
            ax.set_ylim(*limits)
            clipped.append(labels[i].split()[0])
            ax.text(0.99, 0.95, f"y-limits clipped (0.5–99.5 % percentiles); peak |τ| = {peak:.4g}",
                    transform=ax.transAxes, ha="right", va="top", fontsize=8,
                    bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"})
    title = "Control input τ (body FRD frame) [N, N, N·m]"
    if clipped:
        title += f" — start-up peaks clipped on {', '.join(clipped)}"
    return _finish_stack(fig, axes, labels, title, path)


def _uncertainty(logs: Sequence[RunLog], path: Path) -> Path | None:
    est = [(k, log) for k, log in enumerate(logs) if log.has_estimate]
    if not est:
        return None
    fig, axes = new_figure(3)
    labels = ("f_1 (x) [m/s²]", "f_2 (y) [m/s²]", "f_3 (ψ) [rad/s²]")
    single = len(est) == 1
    any_truth = False
    for i in range(3):
        ax = axes[i, 0]
        shown = []
        for k, log in est:
            color = _COLORS[k % len(_COLORS)]
            plot_decimated(ax, log.t, log.f_hat[:, i], color=color, linewidth=1.1,
                       label=f"{log.name}: f̂")
            shown.append(log.f_hat[:, i])
            if log.has_ground_truth:
                any_truth = True
                style = dict(_REF) if single else {"color": color, "linestyle": "--",
                                                   "linewidth": 1.0, "alpha": 0.8}
                plot_decimated(ax, log.t, log.f_u[:, i], label=f"{log.name}: true f_u", **style)
                shown.append(log.f_u[:, i])
        limits, peak = _robust_limits(shown)
        if limits is not None:
            ax.set_ylim(*limits)
            ax.text(0.99, 0.95, f"y-limits clipped (0.5–99.5 % percentiles); peak = {peak:.4g}",
                    transform=ax.transAxes, ha="right", va="top", fontsize=8,
                    bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"})
        ax.set_ylabel(labels[i])
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(loc="best", fontsize=8)
    axes[2, 0].set_xlabel("t [s]")
    what = "estimate f̂ vs true f_u" if any_truth else "estimate f̂ (no ground truth)"
    fig.suptitle(f"Lumped uncertainty: {what} (world NED frame) [m/s², m/s², rad/s²]")
    return save_figure(fig, path)


def plot_runs(logs: Sequence[RunLog], out_dir: Path, prefix: str = "") -> list[Path]:
    """Write the comparison figures of all runs (one colour per run, reference black dashed).

    Files (``prefix`` prepended): ``trajectory.png`` (plane, East right / North up),
    ``tracking.png`` (x, y, ψ vs time), ``errors.png`` (errors, zoom on the first 10 s,
    log-scale norms), ``velocities.png`` (u, v, r vs ν_r), ``control.png`` (τ, y-limits
    clipped to robust percentiles when a start-up spike would hide the rest) and
    ``uncertainty.png`` (f̂ vs f_u; only if some run has an estimate).

    Args:
        logs: Runs to compare (at least one).
        out_dir: Output directory (created if needed).
        prefix: File-name prefix.

    Returns:
        Paths of the written PNG files, in the order above.
    """
    if not logs:
        raise ValueError("plot_runs needs at least one RunLog")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = [
        _trajectory(logs, out_dir / f"{prefix}trajectory.png"),
        _tracking(logs, out_dir / f"{prefix}tracking.png"),
        _errors(logs, out_dir / f"{prefix}errors.png"),
        _velocities(logs, out_dir / f"{prefix}velocities.png"),
        _control(logs, out_dir / f"{prefix}control.png"),
    ]
    unc = _uncertainty(logs, out_dir / f"{prefix}uncertainty.png")
    if unc is not None:
        written.append(unc)
    return written
