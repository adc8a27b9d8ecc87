"""What a tune writes: ``tuned.yaml``, ``report.md``, ``trials.csv`` and the figures.

``tuned.yaml`` is the tune file itself with the chosen gains in its ``usv_controller``
section, the tuned law as ``usv_controller.controller`` and as the only law of
``usv_experiment`` (without anti-windup variants): ``usv_controller --ros-args --params-file
tuned.yaml`` and ``usv experiment tuned.yaml`` take it as it is.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from usv_control.studies.tuning.search import OBJECTIVES, TrialScores, constraints_of, pareto_front
from usv_control.studies.tuning.spec import TuneSpec

__all__ = ["plot_front", "plot_held_out", "report_markdown", "tuned_document", "write_trials",
           "write_tuned"]


def tuned_document(spec: TuneSpec, values: Mapping[str, Any]) -> dict[str, Any]:
    """The tune file's YAML document with ``values`` (dotted names) in ``usv_controller``."""
    doc = yaml.safe_load(spec.source.read_text())
    section = doc.setdefault("usv_controller", {}).setdefault("ros__parameters", {})
    section["controller"] = spec.kind
    for name, value in values.items():
        node = section
        *parents, leaf = name.split(".")
        for key in parents:
            node = node.setdefault(key, {})
        node[leaf] = value
    experiment = doc.setdefault("usv_experiment", {}).setdefault("ros__parameters", {})
    experiment["controllers"] = [spec.kind]
    experiment.pop("anti_windup", None)  # the tuned law runs once, with its own anti-windup
    return doc


def write_tuned(spec: TuneSpec, values: Mapping[str, Any], path: Path, header: str) -> Path:
    """Write :func:`tuned_document` to ``path`` with ``header`` as a comment block."""
    text = yaml.safe_dump(tuned_document(spec, values), sort_keys=False,
                          default_flow_style=None, width=100)
    comment = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines())
    path.write_text(comment + text)
    return path


def write_trials(trials: Sequence, space_names: Sequence[str], path: Path) -> Path:
    """One row per trial: number, state, parameters, objectives, constraints, settled."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["trial", "state", *space_names, *OBJECTIVES, "diverged", "not_settled",
                    "excess", "settled", "starts", "feasible"])
        for t in trials:
            values = list(t.values) if t.values is not None else [""] * len(OBJECTIVES)
            c = list(constraints_of(t)) if t.values is not None else ["", "", ""]
            scores = t.user_attrs.get("scores") or {}
            w.writerow([t.number, t.state.name, *[t.params.get(n, "") for n in space_names],
                        *values, *c, scores.get("settled", ""), scores.get("count", ""),
                        bool(t.values is not None and all(x <= 0 for x in constraints_of(t)))])
    return path


def _f(x: float | None, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{x:.{digits}g}"


def _row(name: str, s: TrialScores, minimum: bool) -> str:
    unit = "" if minimum else " s"
    return (f"| {name} | {s.settled}/{s.count} | {_f(s.values[0])}{unit} | "
            f"{_f(s.median_ratio)}{unit} | {_f(s.worst_ratio)}{unit} | {_f(s.values[1])} | "
            f"{_f(s.values[2])} |")


def report_markdown(spec: TuneSpec, trials: Sequence, chosen, found: TrialScores | None,
                    held: Mapping[str, TrialScores], minimum_kind: str, info: Mapping[str, Any],
                    figures: Sequence[str]) -> str:
    """The tune's report: space, front, the choice and why, found vs held-out.

    Args:
        spec: The tune.
        trials: The study's completed trials.
        chosen: The chosen trial (None: no feasible trial).
        found: The chosen trial's scores on the search starts.
        held: ``{"chosen": ..., "starting gains": ...}`` on the held-out starts.
        minimum_kind: What the ratios divide by (one line).
        info: ``trials``, ``wall_s``, ``storage``, ``executor``.
        figures: File names of the figures.
    """
    st = spec.settings
    ratio_minimum = "settling ratio" if "minimum" in minimum_kind else "settling"
    lines = [
        f"# Tune: {spec.kind} on {spec.source.name}", "",
        f"{info.get('trials', len(trials))} completed trials, {len(spec.search_starts)} starts "
        f"of {st.duration_s:g} s each (seed {st.seed}), then the chosen gains and the "
        f"starting gains on {len(spec.held_out_starts)} held-out starts (seed "
        f"{st.held_out_seed}). Wall time {info.get('wall_s', math.nan):.0f} s on "
        f"{info.get('executor', '?')}; study in `{info.get('storage', '?')}`.", "",
        f"Conditions: planar start error {st.position_error_m[0]:g}–{st.position_error_m[1]:g}"
        f" m (log-uniform) around x_r(0), heading ±{st.heading_error_rad:g} rad, body "
        f"velocity ±{list(st.body_velocity_max)}, disturbance ×{st.disturbance_scale[0]:g}–"
        f"{st.disturbance_scale[1]:g}, actuator lags ×{st.actuator_lag_scale[0]:g}–"
        f"{st.actuator_lag_scale[1]:g}; the first search start is the scenario's own. A start "
        f"is settled when the planar error stays within {st.position_band_m:g} m and the "
        f"heading error within {st.heading_band_rad:g} rad from some time at least "
        f"{st.hold_s:g} s before the end. {minimum_kind}", "",
        "## Search space", "",
        "| parameter | range | scale | starting value | chosen |", "|---|---|---|---|---|"]
    for d in spec.space:
        rng = ("{" + ", ".join(map(str, d.choices)) + "}" if d.kind == "categorical"
               else f"[{d.low:.4g}, {d.high:.4g}]")
        pick = chosen.params.get(d.name) if chosen is not None else None
        lines.append(f"| `{d.name}` | {rng} | {'log' if d.log else 'linear'} | {d.initial} | "
                     f"{_f(pick, 4) if isinstance(pick, float) else pick} |")
    front = pareto_front(trials)
    feasible = sum(all(c <= 0 for c in constraints_of(t)) for t in trials if t.values)
    lines += ["", f"## Pareto front ({len(front)} of {feasible} feasible trials, "
              f"{len(trials)} completed)", "",
              "Objectives, all minimised, means over the search starts: "
              f"{ratio_minimum} (censored for a start that never settles), total variation of "
              "the commands (normalised by their ranges), energy (∫τᵀτ dt, N² s), each run "
              "ending once it has held the bands. "
              "Constraints (passed to the sampler): no start diverged, every start settled, "
              "no command beyond its limit.", "",
              "| trial | " + " | ".join(f"`{d.name}`" for d in spec.space)
              + f" | {ratio_minimum} | total variation | energy [N² s] |",
              "|---|" + "---|" * (len(spec.space) + 3)]
    for t in front:
        mark = " **(chosen)**" if chosen is not None and t.number == chosen.number else ""
        params = " | ".join(_f(t.params[d.name], 4) if isinstance(t.params[d.name], float)
                            else str(t.params[d.name]) for d in spec.space)
        lines.append(f"| {t.number}{mark} | {params} | {_f(t.values[0])} | {_f(t.values[1])} | "
                     f"{_f(t.values[2])} |")
    lines += ["", "## The choice", ""]
    if chosen is None:
        lines += ["**No trial was feasible**: in every trial some start diverged, did not "
                  "settle or exceeded a command limit. `tuned.yaml` keeps the starting gains. "
                  "Widen the ranges, lengthen `duration_s` or raise the budget."]
    else:
        lines += [f"Trial {chosen.number}: the feasible front's best mean {ratio_minimum} is "
                  f"{_f(min(t.values[0] for t in front))}; the trials within "
                  f"{100 * st.smoothness_weight:g} % of it count as equally fast, and of those "
                  f"trial {chosen.number} has the smoothest commands (total variation "
                  f"{_f(chosen.values[1])}), then the least energy."]
    minimum = "minimum" in minimum_kind
    unit = "" if minimum else " [s]"
    lines += ["", "## Found against held-out", "",
              f"| gains, starts | settled | mean {ratio_minimum}{unit} | median{unit} | "
              f"worst settled{unit} | total variation | energy [N² s] |",
              "|---|---|---|---|---|---|---|"]
    if found is not None:
        lines.append(_row("chosen, search starts", found, minimum))
    for name, s in held.items():
        lines.append(_row(f"{name}, held-out starts", s, minimum))
    chosen_held = held.get("chosen")
    if chosen_held is not None and found is not None:
        share = chosen_held.settled / max(1, chosen_held.count)
        lines += ["", f"The chosen gains settle from {chosen_held.settled} of "
                  f"{chosen_held.count} held-out starts ({100 * share:.0f} %) against "
                  f"{found.settled} of {found.count} of the search starts."]
    if figures:
        lines += ["", "## Figures", ""] + [f"![{f}]({f})" for f in figures]
    return "\n".join(lines) + "\n"


def plot_front(trials: Sequence, chosen, path: Path, ratio_label: str) -> Path:
    """Objectives of every completed trial, pairwise; the front and the choice marked."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 4), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 3)
    front = {t.number for t in pareto_front(trials)}
    done = [t for t in trials if t.values is not None and max(t.values) < 1e8]
    ok = [all(c <= 0 for c in constraints_of(t)) for t in done]
    labels = (ratio_label, "total variation", "energy [N² s]")
    for ax, (i, j) in zip(axes, ((0, 1), (0, 2), (1, 2))):
        for feasible, style in ((False, {"marker": "x", "color": "0.6", "label": "infeasible"}),
                                (True, {"marker": "o", "color": "C0", "label": "feasible",
                                        "s": 14})):
            pts = [t for t, f in zip(done, ok) if f == feasible]
            if pts:
                ax.scatter([t.values[i] for t in pts], [t.values[j] for t in pts], **style)
        fr = sorted((t for t in done if t.number in front), key=lambda t: t.values[i])
        if fr:
            ax.plot([t.values[i] for t in fr], [t.values[j] for t in fr], "C1.-", lw=0.8,
                    label="Pareto front")
        if chosen is not None:
            ax.scatter([chosen.values[i]], [chosen.values[j]], marker="*", s=160, color="C3",
                       zorder=5, label=f"chosen (#{chosen.number})")
        ax.set_xlabel(labels[i])
        ax.set_ylabel(labels[j])
        ax.set_xscale("log")
        ax.set_yscale("log")
        _plain_log_ticks(ax)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("tune: every trial's objectives (means over the search starts)")
    fig.savefig(path, dpi=110)
    return path


def _plain_log_ticks(ax) -> None:
    """Log axes labelled with plain numbers at the decades and 2, 5 between (no 2x10^1)."""
    from matplotlib.ticker import LogLocator, NullFormatter, StrMethodFormatter

    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(StrMethodFormatter("{x:g}"))
        axis.set_minor_formatter(NullFormatter())


def plot_held_out(held: Mapping[str, Sequence], path: Path, minimum: bool) -> Path:
    """Per held-out start: settling (ratio) against total variation, both gain settings."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.5, 4.5), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    for k, (name, scores) in enumerate(held.items()):
        x = np.array([s.total_variation for s in scores], float)
        y = np.array([s.ratio for s in scores], float)
        settled = np.array([s.settled for s in scores], bool)
        ax.scatter(x[settled], y[settled], color=f"C{k}", s=16, label=f"{name} (settled)")
        if (~settled).any():
            ax.scatter(x[~settled], y[~settled], color=f"C{k}", marker="^", s=22,
                       label=f"{name} (not settled: censored)")
    ax.set_xlabel("total variation of the commands (normalised)")
    ax.set_ylabel("settling / minimum time" if minimum else "settling time [s]")
    ax.set_xscale("log")
    _plain_log_ticks(ax)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.suptitle("held-out starts: settling against the commands' total variation")
    fig.savefig(path, dpi=110)
    return path
