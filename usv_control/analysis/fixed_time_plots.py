"""Figures of the fixed-time study, headless (Agg canvas, no pyplot), as in :mod:`plots`.

Every function takes the joined results (:class:`usv_control.analysis.fixed_time.GroupResult`
per controller) and writes one PNG. Censored runs (not settled within the horizon) are drawn at
the horizon with an upward triangle, diverged runs as crosses on the bottom edge, so that no run
disappears from a figure.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter

from usv_control.analysis.fixed_time import (
    GroupResult,
    StudySpec,
    group_minimum_time_s,
)
from usv_control.analysis.plots import save_figure

__all__ = ["plot_histograms", "plot_reaching_vs_error", "plot_saturation_ratio",
           "plot_settling_vs_error", "plot_study", "plot_sweep"]

DPI = 110
_COLORS = {"rbf_ftfosmc": "tab:blue", "ftfosmc": "tab:purple", "afntsmc": "tab:red",
           "nftsmc": "tab:green"}
_BOUND = {"color": "black", "linestyle": "--", "linewidth": 1.0}


def _figure(rows: int, cols: int, width: float = 3.3, height: float = 2.8
            ) -> tuple[Figure, np.ndarray]:
    fig = Figure(figsize=(width * cols + 0.4, height * rows + 0.6), dpi=DPI,
                 layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.subplots(rows, cols, squeeze=False)


def _color(kind: str) -> str:
    return _COLORS.get(kind, "tab:gray")


def _scatter_times(ax, d0: np.ndarray, t: np.ndarray, diverged: np.ndarray, horizon: float,
                   color: str) -> None:
    """Settled runs as dots, censored at the horizon (^), diverged on the bottom edge (x)."""
    settled = np.isfinite(t)
    censored = np.isinf(t) & ~diverged
    ax.scatter(d0[settled], t[settled], s=6, color=color, alpha=0.6, linewidths=0,
               label=f"settled ({settled.sum()})")
    if censored.any():
        ax.scatter(d0[censored], np.full(censored.sum(), horizon), s=14, marker="^",
                   color="tab:orange", label=f"> {horizon:g} s ({censored.sum()})")
    if diverged.any():
        ax.scatter(d0[diverged], np.zeros(diverged.sum()), s=14, marker="x", color="black",
                   transform=ax.get_xaxis_transform(), clip_on=False,
                   label=f"diverged ({diverged.sum()})")


def _finish(ax, title: str, ylabel: str | None, d0: np.ndarray | None = None) -> None:
    ax.set_xscale("log")
    if d0 is not None and d0.size:
        ax.set_xlim(float(d0.min()) / 1.3, float(d0.max()) * 1.3)
    ax.set_ylim(bottom=0.0)
    ax.set_title(title, fontsize=9)
    ax.grid(True, which="both", alpha=0.25)
    ax.set_xlabel("initial planar error [m]")
    if ylabel:
        ax.set_ylabel(ylabel)
    ax.legend(fontsize=6, loc="best")


def plot_settling_vs_error(groups: Mapping[str, GroupResult], bound_s: float, path: Path,
                           title: str) -> Path:
    """Settling time vs initial error (log x), one column per controller, with the eq. 24 bound.

    Row 1: position and heading (the study's settling time); row 2: position alone.
    """
    kinds = list(groups)
    fig, axes = _figure(2, max(1, len(kinds)))
    for j, kind in enumerate(kinds):
        g = groups[kind]
        for i, (t, label) in enumerate(((g.settling_s, "position and heading"),
                                        (g.settling_position_s, "position"))):
            ax = axes[i, j]
            _scatter_times(ax, g.starts.position_error_m, t, g.diverged, g.horizon_s,
                           _color(kind))
            ax.axhline(bound_s, label=f"eq. 24 bound {bound_s:.2f} s", **_BOUND)
            _finish(ax, f"{kind}: {label}", "settling time [s]" if j == 0 else None,
                    g.starts.position_error_m)
    fig.suptitle(title)
    return save_figure(fig, path, DPI)


def plot_reaching_vs_error(groups: Mapping[str, GroupResult], bound_s: float, eps: float,
                           path: Path, title: str) -> Path:
    """Reaching time (``max_i |s_i|`` into ``eps``) vs initial error, with the eq. 27 bound."""
    kinds = list(groups)
    fig, axes = _figure(1, max(1, len(kinds)))
    for j, kind in enumerate(kinds):
        g = groups[kind]
        ax = axes[0, j]
        _scatter_times(ax, g.starts.position_error_m, g.reaching_s, g.diverged, g.horizon_s,
                       _color(kind))
        ax.axhline(bound_s, label=f"eq. 27 bound {bound_s:.2f} s", **_BOUND)
        _finish(ax, f"{kind}: |s| <= {eps:g}", "reaching time [s]" if j == 0 else None,
                g.starts.position_error_m)
    fig.suptitle(title)
    return save_figure(fig, path, DPI)


def plot_sweep(rows: Sequence[Mapping[str, object]], path: Path, title: str) -> Path:
    """Bound vs worst measured time over the gain sweep, one column per swept gain.

    Row 1: eq. 24 bound and the worst / median settling time; row 2: eq. 27 bound and the
    worst reaching time. Censored worst values are drawn at the point's horizon (^).
    """
    nominal = [r for r in rows if not r["gain"]]
    gains = list(dict.fromkeys(str(r["gain"]) for r in rows if r["gain"]))
    fig, axes = _figure(2, max(1, len(gains)))
    for j, gain in enumerate(gains):
        pts = sorted(nominal + [r for r in rows if r["gain"] == gain],
                     key=lambda r: float(r["factor"]))
        f = np.array([float(r["factor"]) for r in pts])
        for i, (bound_key, worst_key, label) in enumerate(
                (("bound_s", "worst_s", "settling"),
                 ("bound_reaching_s", "reaching_worst_s", "reaching"))):
            ax = axes[i, j]
            bound = np.array([float(r[bound_key]) for r in pts])
            worst = np.array([float(r[worst_key]) for r in pts])
            ax.plot(f, bound, marker="o", label=f"bound (eq. {24 if i == 0 else 27})",
                    **_BOUND)
            finite = np.isfinite(worst)
            ax.plot(f[finite], worst[finite], marker="s", color="tab:blue",
                    label=f"worst {label}")
            if i == 0:
                median = np.array([float(r["median_s"]) for r in pts])
                ok = np.isfinite(median)
                ax.plot(f[ok], median[ok], marker=".", color="tab:cyan",
                        label=f"median {label}")
            if (~finite).any():  # censored: the worst exceeds the point's horizon
                horizon = np.array([float(r.get("horizon_s", np.nan)) for r in pts])
                ax.scatter(f[~finite], horizon[~finite], marker="^", color="tab:orange",
                           label="worst > horizon (at the horizon)", zorder=4)
            ax.set_xscale("log")
            ax.set_xticks(f, [f"{x:.3g}" for x in f])
            ax.xaxis.set_minor_formatter(NullFormatter())
            ax.set_ylim(bottom=0.0)
            ax.grid(True, which="both", alpha=0.25)
            ax.set_xlabel(f"{gain} / scenario value")
            if j == 0:
                ax.set_ylabel("time [s]")
            ax.set_title(f"{gain}: {label}", fontsize=9)
            ax.legend(fontsize=6)
    fig.suptitle(title)
    return save_figure(fig, path, DPI)


def plot_histograms(variants: Mapping[str, Mapping[str, GroupResult]], path: Path,
                    title: str) -> Path:
    """Histograms of the settled settling times, one panel per variant, one line per controller.

    The legend gives each controller's counts of censored and diverged runs (not in the bars).
    """
    names = list(variants)
    cols = min(3, max(1, len(names)))
    rows = -(-len(names) // cols) if names else 1
    fig, axes = _figure(rows, cols, width=3.8)
    for idx, name in enumerate(names):
        ax = axes[idx // cols, idx % cols]
        finite_all = [g.settling_s[np.isfinite(g.settling_s)] for g in variants[name].values()]
        values = np.concatenate(finite_all) if finite_all else np.zeros(0)
        bins = np.linspace(0.0, max(1.0, float(values.max()) if values.size else 1.0), 31)
        for kind, g in variants[name].items():
            t = g.settling_s
            settled = t[np.isfinite(t)]
            label = (f"{kind} ({settled.size}; {int(np.isinf(t).sum())} > "
                     f"{g.horizon_s:g} s, {int(g.diverged.sum())} div.)")
            ax.hist(settled, bins=bins, histtype="step", color=_color(kind), label=label)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("settling time [s]")
        ax.set_ylabel("runs")
        ax.grid(True, alpha=0.25)
        ax.legend(fontsize=6)
    for idx in range(len(names), rows * cols):
        axes[idx // cols, idx % cols].set_visible(False)
    fig.suptitle(title)
    return save_figure(fig, path, DPI)


def plot_saturation_ratio(groups: Mapping[str, GroupResult],
                          minimum_time: Mapping[str, np.ndarray], path: Path,
                          title: str, box_time: Mapping[str, np.ndarray] | None = None) -> Path:
    """Settling time over the minimum time vs initial error (log-log).

    Without ``box_time``: position settling over ``minimum_time`` (a saturated variant's box
    bound). With it (an actuated variant): settling (position and heading) over the
    time-optimal ``minimum_time`` (filled; starts without one are left out), and position
    settling over the capability-box lower bound ``box_time`` (hollow) beside it.
    """
    fig, axes = _figure(1, 1, width=6.0, height=3.6)
    ax = axes[0, 0]
    d_all = []
    for kind, g in groups.items():
        tmin = minimum_time[kind]
        settling = g.settling_position_s if box_time is None else g.settling_s
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = settling / tmin
        d0 = g.starts.position_error_m
        d_all.append(d0)
        ok = np.isfinite(ratio) & (ratio > 0)
        censored = np.isinf(settling) & ~g.diverged & (tmin > 0)
        what = "" if box_time is None else ", time-optimal"
        ax.scatter(d0[ok], ratio[ok], s=8, color=_color(kind),
                   label=f"{kind} ({ok.sum()} settled{what})")
        if censored.any():  # at least horizon / minimum time
            ax.scatter(d0[censored], g.horizon_s / tmin[censored], s=14, marker="^",
                       facecolors="none", edgecolors=_color(kind),
                       label=f"{kind}: > {g.horizon_s:g} s ({censored.sum()}), at horizon/min")
        if box_time is not None:
            box = g.settling_position_s / box_time[kind]
            fine = np.isfinite(box) & (box > 0)
            ax.scatter(d0[fine], box[fine], s=10, marker="o", facecolors="none",
                       edgecolors=_color(kind), alpha=0.5,
                       label=f"{kind}: position over capability-box lower bound")
    ax.axhline(1.0, label="minimum time", **_BOUND)
    ax.set_xscale("log")
    ax.set_yscale("log")
    if d_all:
        d = np.concatenate(d_all)
        ax.set_xlim(float(d.min()) / 1.5, float(d.max()) * 1.5)
    ax.grid(True, which="both", alpha=0.25)
    ax.set_xlabel("initial planar error [m]")
    ax.set_ylabel("position settling / minimum time" if box_time is None
                  else "settling / minimum time")
    ax.legend(fontsize=7)
    fig.suptitle(title)
    return save_figure(fig, path, DPI)


def plot_study(spec: StudySpec, groups: Mapping[str, Mapping[str, GroupResult]],
               summary: Mapping[str, object], out_dir: Path) -> list[str]:
    """Every figure of the study into ``out_dir``; returns their file names.

    ``settling_vs_error.png`` (primary variant), ``settling_vs_error_<variant>.png`` (the
    others), ``reaching_vs_error.png``, ``sweep.png`` (with a sweep), ``histograms.png`` and
    ``saturation_ratio_<variant>.png`` (saturated and actuated variants; an actuated one's
    ratio is to the time-optimal minimum time of each start, with the capability-box bound
    beside it).
    """
    out_dir = Path(out_dir)
    bound = summary["bound_s"]["total"]
    names: list[str] = []
    primary = spec.primary.name
    for v in spec.variants:
        if v.name not in groups:
            continue
        name = "settling_vs_error.png" if v.name == primary else f"settling_vs_error_{v.name}.png"
        plot_settling_vs_error(groups[v.name], bound, out_dir / name,
                               f"{v.name}: {v.description}")
        names.append(name)
    if primary in groups:
        plot_reaching_vs_error(groups[primary], summary["reaching_bound_s"], spec.bands.surface,
                               out_dir / "reaching_vs_error.png",
                               f"{primary}: reaching time of the sliding variable")
        names.append("reaching_vs_error.png")
    if summary["sweep"]:
        rows = [{k: (np.inf if v is None and k in ("worst_s", "reaching_worst_s") else
                     np.nan if v is None else v) for k, v in r.items()}
                for r in summary["sweep"]]
        plot_sweep(rows, out_dir / "sweep.png",
                   f"gain sweep of {spec.sweep_kind}: bound vs worst measured time")
        names.append("sweep.png")
    plot_histograms({v.name: groups[v.name] for v in spec.variants if v.name in groups},
                    out_dir / "histograms.png", "settling time (settled runs)")
    names.append("histograms.png")
    for v in spec.variants:
        if not v.saturated or v.name not in groups:
            continue
        box = {kind: group_minimum_time_s(g, spec.bands, v.limits, v.plant)
               for kind, g in groups[v.name].items()}
        name = f"saturation_ratio_{v.name}.png"
        limits = ", ".join(f"{x:.3g}" for x in v.limits)
        optimal = {kind: g.minimum_time.time_s for kind, g in groups[v.name].items()
                   if g.minimum_time is not None}
        if v.actuated and len(optimal) == len(box):
            plot_saturation_ratio(groups[v.name], optimal, out_dir / name,
                                  f"{v.name}: settling over the time-optimal minimum time\n"
                                  f"(hollow: over the capability-box bound [{limits}] N, N, "
                                  "N m)", box_time=box)
        else:
            what = "actuator capability" if v.actuated else "saturation"
            plot_saturation_ratio(groups[v.name], box, out_dir / name,
                                  f"{v.name}: settling over the bang-bang minimum time\n"
                                  f"({what} [{limits}] N, N, N m)")
        names.append(name)
    return names
