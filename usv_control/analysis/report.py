"""Markdown report of a comparison: metrics table, fixed-time bound, verdicts on the paper's claims.

The verdicts are computed from the metrics dicts of
:func:`usv_control.analysis.metrics.compute_metrics` (one per run name). The main runs are
``rbf_ftfosmc`` (the proposed controller), ``afntsmc`` and ``nftsmc`` (baselines), optionally
``ftfosmc``.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["Claim", "evaluate_claims", "format_number", "write_report"]

PROPOSED = "rbf_ftfosmc"
BASELINES = ("afntsmc", "nftsmc")
PAPER_LIMIT_S = 0.55
ESTIMATION_REL_TOL = 0.1
TRACKING_TOL = 0.01

SUPPORTED = "SUPPORTED"
PARTLY = "PARTLY SUPPORTED"
NOT_SUPPORTED = "NOT SUPPORTED"
NOT_TESTABLE = "NOT TESTABLE"


@dataclass(frozen=True)
class Claim:
    """Verdict on one claim of the paper.

    Attributes:
        claim: The claim, in short.
        verdict: One of ``SUPPORTED``, ``PARTLY SUPPORTED``, ``NOT SUPPORTED``,
            ``NOT TESTABLE``.
        reason: One-line justification with the numbers.
    """

    claim: str
    verdict: str
    reason: str

    def markdown(self) -> str:
        """The claim as a Markdown bullet."""
        return f"- **{self.claim}** — {self.verdict}: {self.reason}"


def _finite(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def format_number(x: Any, none: str = "–") -> str:
    """Format a number with 4 significant digits; ``None``/non-finite as ``none``."""
    if x is None or isinstance(x, bool):
        return none if x is None else str(x)
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        if not math.isfinite(x):
            return none
        if x == 0.0:
            return "0"
        if 1e-3 <= abs(x) < 1e5:
            return f"{x:.4g}"
        return f"{x:.3e}"
    return str(x)


def _fmt_s(x: Any) -> str:
    """A settling time: ``None`` means the run never settled."""
    return "never" if x is None else f"{format_number(x)} s"


def _triple(values: Any) -> str:
    if not isinstance(values, (list, tuple)) or not values:
        return "–"
    return " / ".join(format_number(v) for v in values)


def _sum(values: Any) -> float | None:
    if not isinstance(values, (list, tuple)) or not values or not all(_finite(v) for v in values):
        return None
    return float(sum(values))


def _mean(values: Any) -> float | None:
    s = _sum(values)
    return None if s is None else s / len(values)


def _missing(metrics: Mapping[str, Mapping], names: Sequence[str]) -> list[str]:
    return [n for n in names if n not in metrics]


def _not_testable_missing(claim: str, missing: Sequence[str], extra: str = "") -> Claim:
    what = ", ".join(missing)
    noun = "run" if len(missing) == 1 else "runs"
    return Claim(claim, NOT_TESTABLE, f"{noun} {what} missing{extra}")


def _claim_limit(metrics: Mapping[str, Mapping], bound: Mapping[str, Any]) -> Claim:
    claim = f"Convergence within the {PAPER_LIMIT_S:g} s upper limit"
    if PROPOSED not in metrics:
        return _not_testable_missing(claim, [PROPOSED])
    ts = metrics[PROPOSED].get("settling_time_s")
    total = bound.get("total")
    bound_txt = (f"the fixed-time bound from the paper's own formulas is {format_number(total)} s"
                 if _finite(total) else "no computed bound given")
    if _finite(ts) and ts <= PAPER_LIMIT_S:
        return Claim(claim, SUPPORTED,
                     f"measured settling time {format_number(ts)} s ≤ {PAPER_LIMIT_S:g} s "
                     f"(an observation, not a bound: {bound_txt})")
    measured = (f"measured settling time {format_number(ts)} s > {PAPER_LIMIT_S:g} s"
                if _finite(ts) else "the run never settles into the band")
    return Claim(claim, NOT_SUPPORTED,
                 f"{measured}; {bound_txt}, so {PAPER_LIMIT_S:g} s is not an upper limit")


def _claim_faster(metrics: Mapping[str, Mapping]) -> Claim:
    claim = "Converges faster than AFNTSMC and NFTSMC"
    missing = _missing(metrics, (PROPOSED, *BASELINES))
    if missing:
        return _not_testable_missing(claim, missing)
    ts = metrics[PROPOSED].get("settling_time_s")
    parts = [f"{PROPOSED} {_fmt_s(ts)}"]
    faster = 0
    slower = []
    for b in BASELINES:
        tb = metrics[b].get("settling_time_s")
        if ts is None:
            parts.append(f"{b} {_fmt_s(tb)}")
            if tb is not None:
                slower.append(b)
            continue
        if tb is None:
            faster += 1
            parts.append(f"{b} never (slower)")
        elif ts < tb:
            faster += 1
            parts.append(f"{b} {_fmt_s(tb)} ({format_number(tb - ts)} s slower, "
                         f"{format_number(tb / ts) if ts > 0 else '∞'}×)")
        elif ts > tb:
            slower.append(b)
            parts.append(f"{b} {_fmt_s(tb)} ({format_number(ts - tb)} s faster than {PROPOSED})")
        else:
            parts.append(f"{b} {_fmt_s(tb)} (equal)")
    reason = "; ".join(parts)
    if ts is None:
        return Claim(claim, NOT_SUPPORTED, f"{PROPOSED} never settles; {reason}")
    if faster == len(BASELINES):
        return Claim(claim, SUPPORTED, reason)
    if slower:
        return Claim(claim, NOT_SUPPORTED, f"slower than {', '.join(slower)}: {reason}")
    return Claim(claim, NOT_SUPPORTED, f"not faster than every baseline: {reason}")


def _claim_chattering(metrics: Mapping[str, Mapping]) -> Claim:
    claim = "Weakens chattering"
    key = "tau_total_variation_after_5s"
    missing = _missing(metrics, (PROPOSED, *BASELINES))
    if missing:
        return _not_testable_missing(claim, missing)
    tv = {n: _sum(metrics[n].get(key)) for n in (PROPOSED, *BASELINES)}
    hf = {n: _mean(metrics[n].get("tau_hf_share")) for n in (PROPOSED, *BASELINES)}
    absent = [n for n, v in tv.items() if v is None]
    if absent:
        return Claim(claim, NOT_TESTABLE, f"{key} not available for {', '.join(absent)}")
    lower = [b for b in BASELINES if tv[PROPOSED] < tv[b]]
    tv_txt = ", ".join(f"{n} {format_number(tv[n])}" for n in tv)
    hf_txt = ", ".join(f"{n} {format_number(hf[n])}" for n in hf)
    reason = (f"ΣTV(τ) over t ≥ 5 s: {tv_txt}; mean HF power share (> f_cut): {hf_txt}; "
              f"lower TV than {len(lower)} of {len(BASELINES)} baselines"
              + (f" ({', '.join(lower)})" if lower else ""))
    if len(lower) == len(BASELINES):
        return Claim(claim, SUPPORTED, reason)
    if lower:
        return Claim(claim, PARTLY, reason)
    return Claim(claim, NOT_SUPPORTED, reason)


def _claim_estimation(metrics: Mapping[str, Mapping]) -> Claim:
    claim = "Accurate estimation of the lumped uncertainty"
    if PROPOSED not in metrics:
        return _not_testable_missing(claim, [PROPOSED])
    rel = metrics[PROPOSED].get("estimation_rmse_relative")
    if not isinstance(rel, (list, tuple)) or not rel:
        return Claim(claim, NOT_TESTABLE,
                     f"{PROPOSED} has no estimate with ground truth (estimation metrics absent)")
    ok = [_finite(v) and v <= ESTIMATION_REL_TOL for v in rel]
    pct = " / ".join("–" if not _finite(v) else f"{100.0 * v:.3g} %" for v in rel)
    reason = (f"estimation RMSE relative to RMS(f_u) (x / y / ψ, last window) = {pct}; "
              f"{sum(ok)} of {len(rel)} axes ≤ {100 * ESTIMATION_REL_TOL:g} %")
    if all(ok):
        return Claim(claim, SUPPORTED, reason)
    if any(ok):
        return Claim(claim, PARTLY, reason)
    return Claim(claim, NOT_SUPPORTED, reason)


def _claim_tracking(metrics: Mapping[str, Mapping]) -> Claim:
    claim = "Tracks accurately"
    if PROPOSED not in metrics:
        return _not_testable_missing(claim, [PROPOSED])
    m = metrics[PROPOSED]
    pos, psi = m.get("rmse_position_m"), m.get("rmse_heading_rad")
    if not (_finite(pos) and _finite(psi)):
        return Claim(claim, NOT_TESTABLE, "steady-state RMSE not available")
    reason = (f"steady RMSE position {format_number(pos)} m (limit {TRACKING_TOL:g}), "
              f"heading {format_number(psi)} rad (limit {TRACKING_TOL:g})")
    if pos <= TRACKING_TOL and psi <= TRACKING_TOL:
        return Claim(claim, SUPPORTED, reason)
    return Claim(claim, NOT_SUPPORTED, reason)


def evaluate_claims(metrics: Mapping[str, Mapping], bound: Mapping[str, Any]) -> list[Claim]:
    """Verdicts on the paper's five claims from the metrics of the runs.

    Args:
        metrics: Run name → metrics dict of :func:`usv_control.analysis.metrics.compute_metrics`.
        bound: Fixed-time bounds [s] (keys such as ``reaching``, ``sliding``, ``total``).

    Returns:
        The claims in order: 0.55 s limit, faster than the baselines, weaker chattering,
        accurate estimation, accurate tracking.
    """
    return [
        _claim_limit(metrics, bound),
        _claim_faster(metrics),
        _claim_chattering(metrics),
        _claim_estimation(metrics),
        _claim_tracking(metrics),
    ]


_COLUMNS = ("run", "settling time [s]", "RMSE position [m]", "RMSE heading [rad]",
            "IAE position [m·s]", "max\\|τ\\| X/Y/N [N, N, N·m]", "TV(τ) X/Y/N",
            "TV(τ) t≥5 s X/Y/N", "control energy [N²·s]", "estimation RMSE x/y/ψ")


def _table(metrics: Mapping[str, Mapping]) -> list[str]:
    lines = ["| " + " | ".join(_COLUMNS) + " |", "|" + "---|" * len(_COLUMNS)]
    for name, m in metrics.items():
        ts = m.get("settling_time_s")
        cells = [
            f"`{name}`",
            "never" if ts is None else format_number(ts),
            format_number(m.get("rmse_position_m")),
            format_number(m.get("rmse_heading_rad")),
            format_number(m.get("iae_position")),
            _triple(m.get("max_abs_tau")),
            _triple(m.get("tau_total_variation")),
            _triple(m.get("tau_total_variation_after_5s")),
            format_number(m.get("control_energy")),
            _triple(m.get("estimation_rmse")),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _rel_link(fig: Path, base: Path) -> str:
    try:
        rel = os.path.relpath(Path(fig).resolve(), base.resolve())
    except ValueError:  # different drive
        rel = str(fig)
    return Path(rel).as_posix()


def write_report(path: Path, metrics: dict[str, dict], bound: dict, figures: Sequence[Path],
                 scenario: dict, notes: Sequence[str] = ()) -> str:
    """Write the Markdown report and return its text.

    Args:
        path: Output ``.md`` file (parent directories are created).
        metrics: Run name → metrics dict of :func:`usv_control.analysis.metrics.compute_metrics`.
        bound: Fixed-time bounds [s], printed as given (e.g. ``reaching``, ``sliding``,
            ``total``, ``rbf_eq47_per_phi``).
        figures: Figure files, linked relative to the report's directory.
        scenario: Scenario description, shown as a JSON code block.
        notes: Free-text remarks, shown as a bullet list.

    Returns:
        The Markdown text written to ``path``.
    """
    path = Path(path)
    lines = ["# Trajectory tracking: RBF-FTFOSMC vs baselines", ""]

    lines += ["## Metrics", ""]
    if metrics:
        lines += _table(metrics)
        lines += ["", "Settling time: planar ‖e_xy‖ and |e_ψ| both inside their bands "
                  "(\"never\": not settled by the end of the run). RMSEs over the final steady "
                  "window; TV = total variation Σ|Δτ| per channel; estimation RMSE of f̂ − f_u "
                  "[m/s², m/s², rad/s²] (\"–\": no estimate or no ground truth)."]
        first = next(iter(metrics.values()))
        params = [f"{k} = {format_number(first[k])}" for k in
                  ("position_band_m", "heading_band_rad", "steady_window_s", "f_cut_hz")
                  if k in first]
        if params:
            lines += ["", "Parameters: " + ", ".join(params) + "."]
    else:
        lines.append("No runs.")
    lines.append("")

    lines += ["## Fixed-time bound (paper's formulas, Table 3 values)", ""]
    if bound:
        for key, value in bound.items():
            unit = " s / φ̄ (φ̄ ∈ (0, 1) not given)" if key.endswith("per_phi") else " s"
            lines.append(f"- `{key}`: {format_number(value)}{unit}" if _finite(value)
                         else f"- `{key}`: {value}")
    else:
        lines.append("- not given")
    lines.append("")

    lines += ["## Claims of the paper", ""]
    lines += [c.markdown() for c in evaluate_claims(metrics, bound)]
    lines.append("")

    if figures:
        lines += ["## Figures", ""]
        for fig in figures:
            fig = Path(fig)
            lines += [f"![{fig.stem}]({_rel_link(fig, path.parent)})", ""]

    lines += ["## Scenario", "", "```json",
              json.dumps(scenario, indent=2, sort_keys=False, default=str), "```", ""]

    if notes:
        lines += ["## Notes", ""]
        lines += [f"- {n}" for n in notes]
        lines.append("")

    text = "\n".join(lines)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return text
