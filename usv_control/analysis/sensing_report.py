"""Figures and ``report.md`` of the sensing study (:mod:`usv_control.analysis.sensing_study`).

One degradation figure per factor (settling time, steady RMSE and total variation of the
command against the level, the controllers overlaid, the median over seeds with the seeds'
range as bars), and a markdown report: the nominal condition, one table per factor and a
verdict per factor. Headless matplotlib (Agg).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from usv_control.analysis.sensing_study import (
    FACTORS,
    SETTLING_TOLERANCE,
    SensingSpec,
    level_label,
)

__all__ = ["plot_factors", "report_markdown"]

_COLOURS = {"rbf_ftfosmc": "tab:red", "ftfosmc": "tab:orange", "afntsmc": "tab:blue",
            "nftsmc": "tab:green"}
_PANELS = (("settling_time_s", "settling time [s]", True),
           ("rmse_position_m", "steady position RMSE [m]", True),
           ("tau_total_variation_per_s", "TV of tau per second [N/s]", True))


def _levels(spec: SensingSpec, factor: str) -> list[str]:
    return [level_label(spec, factor, k) for k in spec.levels[factor]]


def plot_factors(spec: SensingSpec, summary: Mapping[str, Mapping[str, dict]],
                 out_dir: Path, subject: str = "rbf_ftfosmc") -> list[str]:
    """Write ``degradation_<factor>.png`` per factor; returns the file names."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = []
    ideal = summary.get("ideal", {})
    for factor, keys in spec.levels.items():
        labels = _levels(spec, factor)
        x = list(range(len(keys)))
        fig, axes = plt.subplots(1, len(_PANELS), figsize=(4.2 * len(_PANELS), 3.8))
        for ax, (metric, ylabel, log) in zip(axes, _PANELS):
            for kind in spec.controllers:
                med, lo, hi, xs = [], [], [], []
                for i, key in enumerate(keys):
                    entry = summary.get(key, {}).get(kind)
                    if entry is None or entry["median"][metric] is None:
                        continue
                    m = entry["median"][metric]
                    a = entry["min"][metric] if entry["min"][metric] is not None else m
                    b = entry["max"][metric] if entry["max"][metric] is not None else m
                    xs.append(i)
                    med.append(m)
                    lo.append(max(m - a, 0.0))
                    hi.append(max(b - m, 0.0))
                colour = _COLOURS.get(kind)
                if xs:
                    ax.errorbar(xs, med, yerr=[lo, hi], marker="o", capsize=3, label=kind,
                                color=colour, ls="--" if kind in spec.variants else "-")
                base = ideal.get(kind, {}).get("median", {}).get(metric)
                if base is not None and base > 0:
                    ax.axhline(base, color=colour, lw=0.8, ls=":")
            if metric == "settling_time_s":
                ref = ideal.get(subject, {}).get("median", {}).get(metric)
                if ref:
                    ax.axhline(SETTLING_TOLERANCE * ref, color="k", lw=0.8, ls="--",
                               label=f"{SETTLING_TOLERANCE:g}x {subject} ideal")
            if log:
                ax.set_yscale("log")
            ax.set_xticks(x, labels, rotation=30, ha="right", fontsize=8)
            ax.set_ylabel(ylabel)
            ax.grid(True, which="both", alpha=0.3)
        # every controller has an RMSE point; the settling panel adds the tolerance line
        handles, names_ = axes[1].get_legend_handles_labels()
        extra = [(h, n) for h, n in zip(*axes[0].get_legend_handles_labels()) if n not in names_]
        axes[0].legend(handles + [h for h, _ in extra], names_ + [n for _, n in extra],
                       fontsize=7)
        fig.suptitle(f"{FACTORS[factor]}: median over seeds, bars = range; dotted = ideal "
                     "(exact state); a missing point never settled", fontsize=9)
        fig.tight_layout()
        name = f"degradation_{factor}.png"
        fig.savefig(out_dir / name, dpi=110)
        plt.close(fig)
        names.append(name)
    return names


def _f(x: float | None, digits: int = 3, never: str = "never") -> str:
    if x is None:
        return never
    return f"{x:.{digits}g}"


def _cell(entry: dict | None) -> str:
    if entry is None:
        return "-"
    m = entry["median"]
    ts = _f(m["settling_time_s"], 3, "never")
    if entry["never_settled"] and m["settling_time_s"] is not None:
        ts += f" ({entry['never_settled']}/{entry['runs']} never)"
    if entry["diverged"]:
        ts += f" ({entry['diverged']}/{entry['runs']} diverged)"
    return (f"{ts} s / {_f(m['rmse_position_m'], 2)} m / {_f(m['tau_total_variation_per_s'], 3)}"
            f" N/s / {_f(m['seen_position_error_m'], 2)} m")


def report_markdown(spec: SensingSpec, summary: Mapping[str, Mapping[str, dict]],
                    verdict: Mapping[str, dict], figures: Sequence[str],
                    footer: Sequence[str] = (), dds: dict | None = None) -> str:
    """The study's ``report.md``."""
    s = spec.setup
    kinds = list(spec.controllers)
    lines = [f"# Sensing study: {spec.name}{' (quick)' if spec.quick else ''}", "",
             "Each controller on the paper's reference and disturbance, scored on the **true** "
             f"state (settling bands {s.position_band_m:g} m / {s.heading_band_rad:g} rad, "
             f"steady window {s.steady_window_s:g} s of {s.duration_s:g} s), with "
             f"{len(spec.seeds)} sensor seed(s) per condition (median shown). Nominal: "
             f"{spec.meta['nominal']['sensor']}, control at the measurement rate, observer "
             f"{'on' if spec.meta['nominal']['observer'] else 'off'}. One factor varied at a "
             "time (docs/sensing_study.md).", "", "## Verdicts", ""]
    for factor, v in verdict.items():
        lines.append(f"- **{factor}**: {v['text']}")
    lines += ["", "## Ideal (exact state at 1 kHz, the paper's loop)", "",
              "| controller | settling [s] | steady RMSE [m] | TV of tau [N/s] | energy |",
              "|---|---|---|---|---|"]
    for kind in kinds:
        e = summary.get("ideal", {}).get(kind)
        if e is None:
            continue
        m = e["median"]
        lines.append(f"| {kind} | {_f(m['settling_time_s'])} | {_f(m['rmse_position_m'], 3)} | "
                     f"{_f(m['tau_total_variation_per_s'])} | {_f(m['control_energy'])} |")
    for factor, keys in spec.levels.items():
        lines += ["", f"## {FACTORS[factor]}", "",
                  "Cells: settling time / steady position RMSE / total variation of tau per "
                  "second / RMS error of the position the controller was given (steady window).",
                  "", "| level | " + " | ".join(kinds) + " | best |",
                  "|---|" + "---|" * (len(kinds) + 1)]
        for key, label in zip(keys, _levels(spec, factor)):
            group = summary.get(key, {})
            best = dict(verdict[factor]["best"]).get(label, "-")
            lines.append(f"| {label} | " + " | ".join(_cell(group.get(k)) for k in kinds)
                         + f" | {best} |")
        name = f"degradation_{factor}.png"
        if name in figures:
            lines += ["", f"![{factor}]({name})"]
    for name, base in spec.variants.items():
        lines += ["", f"## Variant {name} (of {base})", "",
                  f"Median settling time and total variation of tau per second of `{name}` "
                  f"against `{base}` at the same conditions and seeds.", "",
                  "| factor | level | settling [s] base / variant | TV of tau [N/s] base / "
                  "variant |", "|---|---|---|---|"]
        for factor, keys in spec.levels.items():
            for key, label in zip(keys, _levels(spec, factor)):
                group = summary.get(key, {})
                if base not in group or name not in group:
                    continue
                a, b = group[base]["median"], group[name]["median"]
                lines.append(f"| {factor} | {label} | {_f(a['settling_time_s'])} / "
                             f"{_f(b['settling_time_s'])} | "
                             f"{_f(a['tau_total_variation_per_s'])} / "
                             f"{_f(b['tau_total_variation_per_s'])} |")
    if dds:
        lines += ["", "## The nominal point over DDS", ""] + list(dds.get("lines", []))
    if footer:
        lines += [""] + list(footer)
    return "\n".join(lines) + "\n"
