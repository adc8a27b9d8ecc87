"""Summary, verdicts, per-start table and Markdown report of the fixed-time study.

:func:`evaluate` reduces the joined results (:func:`usv_control.analysis.fixed_time.collect`)
to a JSON-ready summary with the verdicts; :func:`report_markdown` writes it as ``report.md``;
:func:`starts_rows` gives one row per run for ``starts.csv``. Definitions: docs/fixed_time.md.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from usv_control.analysis.fixed_time import (
    GroupResult,
    StudySpec,
    TimeSummary,
    Verdict,
    decade_edges,
    fixed_time_verdict,
    group_minimum_time_s,
    per_decade,
    plant_accelerations,
    reaching_bound_s,
    reaching_verdict,
    saturation_verdict,
    scaling_verdict,
    slope_per_decade,
    summarize_times,
    sweep_verdict,
)
from usv_control.analysis.metrics import to_jsonable
from usv_control.control.bounds import total_time_bound
from usv_sim.disturbance import PaperDisturbance
from usv_sim.simulation import MAX_SPEED

__all__ = ["STARTS_COLUMNS", "evaluate", "report_markdown", "starts_rows"]

PROPOSED = "rbf_ftfosmc"
BASELINES = ("afntsmc", "nftsmc")
FTFOSMC_KINDS = ("rbf_ftfosmc", "ftfosmc")

STARTS_COLUMNS = ("group", "controller", "start", "position_error_m", "heading_error_rad",
                  "u0", "v0", "r0", "status", "settling_s", "settling_position_s",
                  "settling_heading_s", "reaching_s", "diverged_at_s", "minimum_time_s",
                  "minimum_time_box_s", "minimum_time_status")


def _bound_gains(spec: StudySpec):
    configs = spec.primary.controllers
    kind = next((k for k in FTFOSMC_KINDS if k in configs), None)
    if kind is not None:
        return configs[kind]
    return next(iter(configs.values()))


def _summaries(g: GroupResult, bound_s: float, reach_bound_s: float) -> dict[str, TimeSummary]:
    d0 = g.starts.position_error_m
    h = g.horizon_s
    return {
        "settling": summarize_times(g.settling_s, d0, g.diverged_at_s, h, bound_s),
        "position": summarize_times(g.settling_position_s, d0, g.diverged_at_s, h, bound_s),
        "heading": summarize_times(g.settling_heading_s, d0, g.diverged_at_s, h, bound_s),
        "reaching": summarize_times(g.reaching_s, d0, g.diverged_at_s, h, reach_bound_s),
    }


def _minimum_times(spec: StudySpec, g: GroupResult, saturation: Sequence[float],
                   plant: str) -> np.ndarray:
    """The box bound per start (the saturation's, or the actuators' capability)."""
    return group_minimum_time_s(g, spec.bands, saturation, plant)


def _ratio_stats(ratio: np.ndarray) -> dict[str, Any]:
    finite = ratio[np.isfinite(ratio)]
    return {"count": int(finite.size),
            "min": float(np.min(finite)) if finite.size else None,
            "median": float(np.median(finite)) if finite.size else None,
            "max": float(np.max(finite)) if finite.size else None}


def _optimal_ratio(g: GroupResult) -> np.ndarray:
    """Settling time (position and heading) over the start's time-optimal minimum time.

    NaN where the minimum time is not known (not converged, not solved) or the run did not
    settle; the minimum time is that of entering both bands, so the numerator is the settling
    time of both.
    """
    tmin = g.minimum_time.time_s
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(np.isfinite(tmin) & (tmin > 0), g.settling_s / tmin, np.nan)


def _minimum_time_summary(m: Any, bound_s: float, error_m: np.ndarray) -> dict[str, Any]:
    """Counts and figures of an actuated variant's time-optimal minimum times."""
    t = m.time_s
    ok = np.isfinite(t)
    above = ok & (t > bound_s)
    return {
        "starts": int(t.size), "converged": int(ok.sum()),
        "not_converged": int(sum(x.startswith("not converged") for x in m.status)),
        "not_solved": int(sum(x.startswith("not solved") for x in m.status)),
        "replay_outside": int(np.count_nonzero(ok & ~m.replay_in_band)),
        "median_s": float(np.median(t[ok])) if ok.any() else None,
        "min_s": float(np.min(t[ok])) if ok.any() else None,
        "max_s": float(np.max(t[ok])) if ok.any() else None,
        "over_box": _ratio_stats(np.where(ok & (m.box_s > 0), t / np.where(m.box_s > 0,
                                                                            m.box_s, 1.0),
                                          np.nan)),
        "above_bound": int(above.sum()),
        "above_bound_min_error_m": float(np.min(error_m[above])) if above.any() else None,
    }


def evaluate(spec: StudySpec, groups: Mapping[str, Mapping[str, GroupResult]]) -> dict:
    """Summaries, per-decade tables, sweep rows, minimum-time ratios and verdicts.

    Returns:
        A JSON-ready dict (non-finite numbers as ``None``; the ``*_text`` fields keep
        "> horizon"): ``study``, ``bound_s``, ``groups`` (variant -> controller -> summaries),
        ``sweep`` (rows), ``saturation`` (per saturated variant), ``verdicts``.
    """
    base = _bound_gains(spec)
    bound = total_time_bound(base.ftfosmc)
    bound_s = bound["total"]
    reach_s = reaching_bound_s(base)
    edges = decade_edges(*spec.sampling.position_error_m)
    out_groups: dict[str, Any] = {}
    verdicts: list[Verdict] = []
    kept: dict[str, dict[str, dict[str, TimeSummary]]] = {}
    for v in spec.variants:
        rows = {}
        for kind, g in groups.get(v.name, {}).items():
            s = _summaries(g, bound_s, reach_s)
            kept.setdefault(v.name, {})[kind] = s
            d0 = g.starts.position_error_m
            row: dict[str, Any] = {k: _summary_json(x) for k, x in s.items()}
            row["decades_settling"] = _texts(per_decade(g.settling_s, d0, g.diverged_at_s,
                                                        g.horizon_s, edges), g.horizon_s)
            row["decades_position"] = _texts(per_decade(g.settling_position_s, d0,
                                                        g.diverged_at_s, g.horizon_s, edges),
                                             g.horizon_s)
            row["slope_settling_s_per_decade"] = slope_per_decade(g.settling_s, d0)[0]
            row["slope_position_s_per_decade"] = slope_per_decade(g.settling_position_s, d0)[0]
            if v.saturated:
                box_ratio = _ratio_stats(g.settling_position_s
                                         / _minimum_times(spec, g, v.limits, v.plant))
                if v.actuated and g.minimum_time is not None:
                    row["minimum_time_ratio"] = _ratio_stats(_optimal_ratio(g))
                    row["minimum_time_box_ratio"] = box_ratio
                else:
                    row["minimum_time_ratio"] = box_ratio
            rows[kind] = row
        out_groups[v.name] = rows
    primary = spec.primary
    prim = kept.get(primary.name, {})
    for kind in FTFOSMC_KINDS:
        if kind in prim:
            verdicts.append(fixed_time_verdict(kind, prim[kind]["settling"],
                                               prim[kind]["position"], bound_s))
    for kind in FTFOSMC_KINDS:
        if kind in prim:
            verdicts.append(reaching_verdict(kind, prim[kind]["reaching"], reach_s,
                                             spec.bands.surface))
    if PROPOSED in prim and any(b in prim for b in BASELINES):
        slopes = {k: tuple(slope_per_decade(groups[primary.name][k].settling_position_s,
                                            groups[primary.name][k].starts.position_error_m))
                  for k in prim}
        decades = {k: out_groups[primary.name][k]["decades_position"] for k in prim}
        verdicts.append(scaling_verdict(slopes, decades, PROPOSED,
                                        tuple(b for b in BASELINES if b in prim)))
    saturation: dict[str, Any] = {}
    for v in spec.variants:
        if not v.saturated or v.name not in kept:
            continue
        a_xy, a_psi = plant_accelerations(v.plant, v.limits)
        critical = a_xy * bound_s**2 / 4.0  # 2 sqrt(d / a) = bound
        ratios = {}
        optimal = None
        for kind, g in groups[v.name].items():
            if v.actuated and g.minimum_time is not None:
                ratios[kind] = _optimal_ratio(g)
                optimal = _minimum_time_summary(g.minimum_time, bound_s,
                                                g.starts.position_error_m)
            else:
                ratios[kind] = g.settling_position_s / _minimum_times(spec, g, v.limits,
                                                                       v.plant)
        mean_yaw, peak_yaw = _disturbance_yaw(v.disturbance_scale, v.horizon_s)
        saturation[v.name] = {"a_xy_m_s2": a_xy, "a_psi_rad_s2": a_psi,
                              "critical_error_m": critical,
                              "disturbance_scale": v.disturbance_scale,
                              "actuated": v.actuated, "limits": list(v.limits),
                              "disturbance_mean_yaw_n_m": mean_yaw,
                              "disturbance_peak_yaw_n_m": peak_yaw}
        notes: list[str] = []
        if v.actuated:
            cap = v.limits
            notes.append(
                f"through the allocator and the CyberShip II actuators at "
                f"{1.0 / v.control_period_s:g} Hz (anti-windup {v.anti_windup}), whose "
                f"capability at rest is |X| <= {cap[0]:.3g} N, |Y| <= {cap[1]:.3g} N, "
                f"|N| <= {cap[2]:.3g} N m (each axis alone)")
            if v.disturbance_scale > 0:
                verb = "exceeds" if mean_yaw > cap[2] else "is below"
                notes.append(f"the disturbance's yaw moment (x{v.disturbance_scale:g}: mean "
                             f"{mean_yaw:.3g} N m, peak {peak_yaw:.3g} N m) {verb} the "
                             f"{cap[2]:.3g} N m the actuators can give"
                             + (", so the heading cannot be held from any start"
                                if mean_yaw > cap[2] else ""))
            else:
                notes.append("no disturbance: only the actuators' limits and dynamics")
            if optimal is not None:
                saturation[v.name]["minimum_time"] = optimal
                notes.append(_minimum_time_note(optimal, bound_s))
        labels = ({"ratio_label": "settling/time-optimal minimum time",
                   "critical_label": "the capability-box lower bound"}
                  if optimal is not None else {})
        verdicts.append(saturation_verdict(
            v.name, {k: s["settling"] for k, s in kept[v.name].items()},
            {k: s["position"] for k, s in kept[v.name].items()}, ratios, bound_s, critical,
            what="the real actuators" if v.actuated else "saturation", notes=notes, **labels))
    sweep_rows = []
    for p in spec.sweep:
        g = groups.get(p.name, {}).get(spec.sweep_kind)
        if g is None:
            continue
        b = p.bound_s
        s = summarize_times(g.settling_s, g.starts.position_error_m, g.diverged_at_s,
                            g.horizon_s, b["total"])
        r = summarize_times(g.reaching_s, g.starts.position_error_m, g.diverged_at_s,
                            g.horizon_s, b["reaching"])
        sweep_rows.append({
            "name": p.name, "gain": p.gain, "factor": p.factor,
            "value": p.value,
            "bound_s": b["total"], "bound_reaching_s": b["reaching"],
            "bound_sliding_s": b["sliding"], "runs": s.runs, "censored": s.censored,
            "diverged": s.diverged, "median_s": s.median_s, "worst_s": s.worst_s,
            "median_text": s.text(s.median_s), "worst_text": s.text(s.worst_s),
            "above": s.above, "horizon_s": g.horizon_s,
            "worst_over_bound": s.worst_s / b["total"],
            "worst_over_bound_text": (f"> {g.horizon_s / b['total']:.2f}"
                                      if math.isinf(s.worst_s) else
                                      f"{s.worst_s / b['total']:.2f}"),
            "reaching_worst_s": r.worst_s, "reaching_worst_text": r.text(r.worst_s),
            "reaching_censored": r.censored})
    if sweep_rows:
        verdicts.append(sweep_verdict(sweep_rows))
    study = {
        "name": spec.name, "seed": spec.seed, "quick": spec.quick, "chunk": spec.chunk,
        "exact": spec.exact, "control_period_s": spec.control_period_s, "step_s": spec.step_s,
        "sampling": dataclasses.asdict(spec.sampling), "bands": dataclasses.asdict(spec.bands),
        "variants": [{"name": v.name, "description": v.description, "starts": v.starts,
                      "horizon_s": v.horizon_s, "plant": v.plant,
                      "disturbance_scale": v.disturbance_scale,
                      "saturation": list(v.saturation),
                      "actuated": v.actuated,
                      "control_period_s": v.control_period_s or spec.control_period_s,
                      "anti_windup": v.anti_windup, "limits": list(v.limits),
                      "controllers": list(v.controllers)} for v in spec.variants],
        "sweep": {"controller": spec.sweep_kind, "starts": spec.sweep_starts,
                  "horizon_s": spec.sweep_horizon_s,
                  "points": [p.name for p in spec.sweep]},
        "runs": sum(len(g.settling_s) for rows in groups.values() for g in rows.values()),
    }
    return to_jsonable({
        "study": study, "bound_s": bound, "reaching_bound_s": reach_s,
        "groups": out_groups, "sweep": sweep_rows, "saturation": saturation,
        "verdicts": [dataclasses.asdict(v) for v in verdicts],
        "verdicts_markdown": [v.markdown() for v in verdicts]})


def _minimum_time_note(m: dict[str, Any], bound_s: float) -> str:
    """One verdict note on an actuated variant's time-optimal minimum times."""
    text = (f"the time-optimal minimum time (docs/minimum_time.md) converged for "
            f"{m['converged']} of {m['starts']} starts ({m['not_converged']} not converged, "
            f"{m['not_solved']} not solved: beyond reach within the horizon, or a --quick "
            f"plan)")
    if m["converged"]:
        box = m["over_box"]
        text += (f": {m['min_s']:.3g}-{m['max_s']:.3g} s (median {m['median_s']:.3g} s), "
                 f"{box['min']:.2f}-{box['max']:.2f} times the capability-box bound (median "
                 f"{box['median']:.2f}); above the {bound_s:.2f} s bound for "
                 f"{m['above_bound']} of them"
                 + (f" (from {m['above_bound_min_error_m']:.3g} m)" if m["above_bound"] else ""))
        if m["replay_outside"]:
            text += (f"; for {m['replay_outside']} the replay through the numpy plant ends "
                     "outside twice the terminal set")
    return text


def _disturbance_yaw(scale: float, horizon_s: float) -> tuple[float, float]:
    """Mean and peak of the eq. 48 yaw moment over ``[0, horizon_s]`` at ``scale`` [N m]."""
    d = PaperDisturbance(scale)
    t = np.linspace(0.0, horizon_s, max(2, int(horizon_s * 100) + 1))
    n = np.array([d.components(float(x))[2] for x in t])
    return float(np.mean(n)), float(np.max(np.abs(n)))


def _summary_json(s: TimeSummary) -> dict[str, Any]:
    d = dataclasses.asdict(s)
    d["median_text"] = s.text(s.median_s)
    d["p90_text"] = s.text(s.p90_s)
    d["worst_text"] = s.text(s.worst_s)
    return d


def _time_text(x: float, horizon_s: float) -> str:
    if math.isnan(x):
        return "–"
    return f"> {horizon_s:g} s" if math.isinf(x) else f"{x:.2f} s"


def _texts(rows: list[dict[str, Any]], horizon_s: float) -> list[dict[str, Any]]:
    for r in rows:
        r["median_text"] = _time_text(float(r["median_s"]), horizon_s)
        r["worst_text"] = _time_text(float(r["worst_s"]), horizon_s)
    return rows


def starts_rows(spec: StudySpec, groups: Mapping[str, Mapping[str, GroupResult]]
                ) -> list[tuple]:
    """One row per run, in :data:`STARTS_COLUMNS` order (``inf``: censored, ``nan``: none).

    ``minimum_time_s`` is the start's time-optimal minimum time in an actuated variant (NaN
    where it is not known: ``minimum_time_status`` says why) and the box bound in a saturated
    one; ``minimum_time_box_s`` is the box bound (the capability's for the actuators).
    """
    saturated = {v.name: v for v in spec.variants if v.saturated}
    rows = []
    for group, kinds in groups.items():
        for kind, g in kinds.items():
            v = saturated.get(group)
            n = len(g.settling_s)
            box = (_minimum_times(spec, g, v.limits, v.plant) if v is not None
                   else np.full(n, np.nan))
            if v is not None and v.actuated and g.minimum_time is not None:
                tmin, why = g.minimum_time.time_s, g.minimum_time.status
            else:
                tmin, why = box, ["saturation box" if v is not None else ""] * n
            st = g.starts
            for i in range(n):
                status = ("diverged" if math.isfinite(g.diverged_at_s[i]) else
                          "censored" if math.isinf(g.settling_s[i]) else "settled")
                rows.append((group, kind, i, float(st.position_error_m[i]),
                             float(st.heading_error_rad[i]), *map(float, st.nu0[i]), status,
                             float(g.settling_s[i]), float(g.settling_position_s[i]),
                             float(g.settling_heading_s[i]), float(g.reaching_s[i]),
                             float(g.diverged_at_s[i]), float(tmin[i]), float(box[i]),
                             why[i]))
    return rows


def _minimum_time_paragraph(m: Mapping[str, Any], bound_s: float) -> str:
    """The report's lines on an actuated variant's time-optimal minimum times."""
    text = (f"Time-optimal minimum time per start (docs/minimum_time.md: hull, actuator model "
            f"and servos, into the settling bands while moving with the reference; one "
            f"optimal control problem per start, CasADi + IPOPT): converged for "
            f"{m['converged']} of {m['starts']} starts, {m['not_converged']} did not converge "
            f"and {m['not_solved']} were not solved (beyond reach within the horizon, or a "
            f"--quick plan); their ratios are left out.")
    if m["converged"]:
        box = m["over_box"]
        text += (f" Minimum time {m['min_s']:.2f}–{m['max_s']:.2f} s (median "
                 f"{m['median_s']:.2f} s), {box['min']:.2f}–{box['max']:.2f} times the "
                 f"capability-box lower bound (median {box['median']:.2f}); "
                 f"{m['above_bound']} above the {bound_s:.2f} s bound.")
        if m["replay_outside"]:
            text += (f" For {m['replay_outside']} the replay of the optimal commands through "
                     "the numpy plant ends outside twice the terminal set.")
    return text


def _t(x: Any) -> str:
    return "–" if x is None else f"{x:.2f}"


def report_markdown(summary: Mapping[str, Any], figures: Sequence[str] = (),
                    footer: Sequence[str] = ()) -> str:
    """The study's ``report.md`` from :func:`evaluate`'s summary.

    Args:
        summary: :func:`evaluate`'s dict.
        figures: File names of the figures (relative to the report).
        footer: Extra lines (wall time, executor).
    """
    st = summary["study"]
    b = summary["bound_s"]
    bands = st["bands"]
    samp = st["sampling"]
    lines = [f"# Fixed-time study: {st['name']}" + (" (quick)" if st["quick"] else ""), ""]
    lo, hi = samp["position_error_m"]
    lines += [
        f"{st['runs']} closed-loop runs. Starts (seed {st['seed']}): initial planar error "
        f"log-uniform over {lo:g}–{hi:g} m in a random direction, heading error uniform in "
        f"±{samp['heading_error_rad']:.4g} rad, body velocity uniform in "
        f"±[{', '.join(f'{x:g}' for x in samp['body_velocity_max'])}] (m/s, m/s, rad/s); "
        f"the same starts for every controller. Settling: ||e_xy|| <= {bands['position_m']:g} m "
        f"and |e_psi| <= {bands['heading_rad']:g} rad from then on (the later of the two); "
        f"reaching: max_i |s_i| <= eps = {bands['surface']:g} from then on. Control period "
        f"{st['control_period_s'] * 1e3:g} ms, RK4 step {st['step_s'] * 1e3:g} ms. A run "
        "diverged when a command or state became non-finite or a body velocity component "
        f"reached {MAX_SPEED:g} m/s or rad/s (the batch's rule, docs/batch.md).", "",
        f"Eq. 24 bound (Table 3 gains): {b['total']:.2f} s = {b['reaching']:.2f} s reaching "
        f"(eq. 27) + {b['sliding']:.2f} s sliding (eq. 34-36). Censored runs (not settled "
        "within the horizon) appear as \"> horizon\" and count in the medians and the worst "
        "value; diverged runs are counted apart with their time and excluded from the "
        "statistics.", ""]
    lines += ["## Verdicts", ""] + list(summary["verdicts_markdown"]) + [""]
    lines += ["## Settling time per variant and controller", "",
              "| variant | controller | runs | settled | > horizon | diverged (t) | median | "
              "p90 | worst | position: median / worst | heading worst | reaching: median / "
              "worst | s/decade (position) |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    variants = {v["name"]: v for v in st["variants"]}
    for vname, rows in summary["groups"].items():
        for kind, r in rows.items():
            s, p, h, re_ = r["settling"], r["position"], r["heading"], r["reaching"]
            div = str(s["diverged"])
            if s["diverged"]:
                first, _, last = s["diverged_at_s"]
                div += f" ({first:.3f}–{last:.3f} s)"
            slope = r["slope_position_s_per_decade"]
            lines.append(
                f"| {vname} | {kind} | {s['runs']} | {s['settled']} | {s['censored']} | {div} "
                f"| {s['median_text']} | {s['p90_text']} | {s['worst_text']} "
                f"| {p['median_text']} / {p['worst_text']} | {h['worst_text']} | "
                f"{re_['median_text']} / {re_['worst_text']} | "
                f"{'–' if slope is None else f'{slope:+.2f}'} |")
    def conditions(v: Mapping[str, Any]) -> str:
        text = f"{v['starts']} starts, {v['horizon_s']:g} s"
        if v.get("actuated"):
            text += (f"; thrust allocator and CyberShip II actuator model, "
                     f"{1.0 / v['control_period_s']:g} Hz control, clip ["
                     + ", ".join(f"{x:g}" for x in v["saturation"])
                     + f"], anti-windup {v['anti_windup']}")
        return text

    lines += ["", "Variants: " + "; ".join(
        f"**{n}**: {v['description']} ({conditions(v)})" for n, v in variants.items()), ""]
    prim = st["variants"][0]["name"]
    lines += [f"## By initial error ({prim})", "",
              "Median / worst settling time (position and heading; position alone) per decade of "
              "initial error; counts of censored (c) and diverged (d) runs.", ""]
    rows = summary["groups"].get(prim, {})
    if rows:
        first = next(iter(rows.values()))["decades_settling"]
        head = " | ".join(f"{d['lo_m']:g}–{d['hi_m']:g} m" for d in first)
        lines += [f"| controller | time | {head} |", "|---|---|" + "---|" * len(first)]
        for kind, r in rows.items():
            for label, key in (("settling", "decades_settling"),
                               ("position", "decades_position")):
                cells = []
                for d in r[key]:
                    cell = f"{d['median_text']} / {d['worst_text']}"
                    if d["censored"] or d["diverged"]:
                        cell += f" ({d['censored']}c, {d['diverged']}d)"
                    cells.append(cell if d["runs"] else "–")
                lines.append(f"| {kind} | {label} | " + " | ".join(cells) + " |")
        lines.append("")
    if summary["sweep"]:
        sw = st["sweep"]
        lines += [f"## Gain sweep ({sw['controller']}, {sw['starts']} starts per point)", "",
                  "One gain scaled at a time (surface: alpha_s and beta_s together). Each point "
                  "has its own horizon; where it exceeds the bound, a run censored there "
                  "violates the bound.", "",
                  "| point | value | horizon | eq. 24 bound | worst settling | median | "
                  "worst / bound | eq. 27 bound | worst reaching | > horizon | diverged |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in summary["sweep"]:
            value = "–" if r["value"] is None else f"{r['value']:.4g}"
            tight = r["worst_over_bound_text"]
            lines.append(
                f"| {r['name']} | {value} | {r['horizon_s']:g} s | "
                f"{r['bound_s']:.2f} s | {r['worst_text']} | {r['median_text']} | {tight} | "
                f"{r['bound_reaching_s']:.2f} s | {r['reaching_worst_text']} | {r['censored']} "
                f"| {r['diverged']} |")
        lines.append("")
    if summary["saturation"]:
        lines += ["## Saturation and actuators: settling time over the minimum time", ""]
        for vname, sat in summary["saturation"].items():
            lim = ", ".join(f"{x:.3g}" for x in sat["limits"])
            what = (f"the actuators' capability at rest [{lim}] N, N, N m (each axis alone, "
                    "`actuated.capability`: an optimistic box)" if sat["actuated"] else
                    f"|tau| <= [{lim}] N, N, N m")
            box = "capability-box lower bound" if sat["actuated"] else "bang-bang time"
            lines.append(
                f"**{vname}** (disturbance x{sat['disturbance_scale']:g}; {what}): largest "
                f"accelerations at rest {sat['a_xy_m_s2']:.4f} m/s² (planar) and "
                f"{sat['a_psi_rad_s2']:.4f} rad/s² (yaw); the rest-to-rest {box} "
                f"2 sqrt(d / a) exceeds the eq. 24 bound beyond d = a T² / 4 = "
                f"{sat['critical_error_m']:.3g} m.")
            m = sat.get("minimum_time")
            if m is not None:
                lines += ["", _minimum_time_paragraph(m, summary["bound_s"]["total"])]
            lines.append("")
            if m is None:
                lines += ["| controller | settled (position) | position settling / minimum "
                          "time: min | median | max |", "|---|---|---|---|---|"]
            else:
                lines += ["| controller | settled, with a minimum time | settling / "
                          "time-optimal minimum time: min | median | max | position settling "
                          "/ capability-box lower bound: min | median | max |",
                          "|---|---|---|---|---|---|---|---|"]
            for kind, r in summary["groups"].get(vname, {}).items():
                q = r.get("minimum_time_ratio") or {}
                row = (f"| {kind} | {q.get('count', 0)} of {r['position']['runs']} | "
                       f"{_t(q.get('min'))} | {_t(q.get('median'))} | {_t(q.get('max'))} |")
                if m is not None:
                    b = r.get("minimum_time_box_ratio") or {}
                    row += f" {_t(b.get('min'))} | {_t(b.get('median'))} | {_t(b.get('max'))} |"
                lines.append(row)
            lines.append("")
    if figures:
        lines += ["## Figures", ""] + [f"![{f}]({f})" for f in figures] + [""]
    lines += ["Definitions, method and how to run on a cluster: docs/fixed_time.md.", ""]
    lines += list(footer)
    return "\n".join(lines).rstrip() + "\n"
