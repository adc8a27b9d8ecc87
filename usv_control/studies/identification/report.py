"""The identification's report: coefficients with confidence, predictions, a figure.

``report_markdown`` writes the table a user reads before trusting the model (each coefficient
with twice its standard error, the bounds that held, and against a known model when one is
given: the relative error), the held-out one-step and free-run prediction errors of the fitted
model (and of the known one), and what the fit cannot tell (the rigid-body / added-mass split).
``plot_prediction`` draws the held-out free run against the measured track and the fit's
velocities (matplotlib, Agg).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from usv_control.studies.identification.fit import COEFFICIENTS, ModelFit, Record, true_theta
from usv_control.studies.identification.validate import Prediction
from usv_sim.parameters import CyberShip2Params

__all__ = ["plot_prediction", "report_markdown"]

_UNITS = {"m11": "kg", "m22": "kg", "m23": "kg m", "m33": "kg m^2", "X_u": "kg/s",
          "X_uu": "kg/m", "X_uuu": "kg s/m^2", "Y_v": "kg/s", "Y_vv": "kg/m", "Y_rv": "kg",
          "Y_r": "kg m/s", "Y_vr": "kg", "Y_rr": "kg m", "N_v": "kg m/s", "N_vv": "kg",
          "N_rv": "kg m", "N_r": "kg m^2/s", "N_vr": "kg m", "N_rr": "kg m^2"}


def _row(name: str, fit: ModelFit, truth: np.ndarray | None) -> str:
    value, std = fit.coefficient(name)
    held = " (at bound)" if name in fit.at_bound else ""
    conf = "" if math.isnan(std) else f" ± {2.0 * std:.4g}"
    cells = [f"`{name}`", _UNITS[name], f"{value:.5g}{conf}{held}"]
    if truth is not None:
        true = float(truth[COEFFICIENTS.index(name)])
        rel = "" if true == 0.0 else f"{100.0 * (value - true) / abs(true):+.1f} %"
        cells += [f"{true:.5g}", rel]
    return "| " + " | ".join(cells) + " |"


def _prediction_rows(label: str, p: Prediction) -> str:
    one = ", ".join(f"{x:.3g}" for x in p.one_step_rms)
    return (f"| {label} | {one} | {100 * p.position_rms_m:.2f} | {100 * p.position_max_m:.2f} "
            f"| {p.heading_rms_rad:.4f} |")


def report_markdown(fit: ModelFit, info: dict, held_out: Prediction, out_file: Path,
                    truth: CyberShip2Params | None = None,
                    truth_prediction: Prediction | None = None,
                    rigid_body_given: bool = False) -> str:
    """The report (see the module text); returns its text."""
    known = true_theta(truth) if truth is not None else None
    head = "| coefficient | unit | fitted (± 2 sigma) |"
    rule = "|---|---|---|"
    if known is not None:
        head += f" {truth.name} | error |"
        rule += "---|---|"
    lines = [
        f"# Identified vessel model `{fit.params.name}`",
        "",
        f"From `{info['bag']}`: measurements {info['measurements']}, commands "
        f"{info['commands']}; {info['samples']} samples every {1000 * info['interval_s']:.1f} "
        f"ms over {info['duration_s']:.1f} s ({info['bridged']} bridged), velocity from "
        f"{info['velocity']}. Fitted on {info['fit_s']:.1f} s ({fit.windows} windows of "
        f"{info['window_s']:g} s), held out: the last {held_out.duration_s:.1f} s. "
        f"Written to `{out_file}`.",
        "",
        "Model (usv_sim.cybership2): `M nu_dot + C(nu) nu + D(nu) nu = tau`, `M` symmetric, "
        "`C` from `M`; fitted in integral form by bounded least squares "
        "(docs/identification.md). The errors are from the residuals of overlapping windows: "
        "optimistic; the held-out prediction below is the honest check.",
        "",
        head, rule, *[_row(n, fit, known) for n in COEFFICIENTS],
        "",
        "Window residual RMS: " + ", ".join(f"{x:.3g}" for x in fit.residual_rms)
        + " (N s, N s, N m s).",
        "",
        "## Held-out prediction",
        "",
        "| model | one-step velocity RMS (m/s, m/s, rad/s) | free-run position RMS (cm) | "
        "max (cm) | heading RMS (rad) |",
        "|---|---|---|---|---|",
        _prediction_rows("identified", held_out),
    ]
    if truth_prediction is not None:
        lines.append(_prediction_rows(truth.name, truth_prediction))
    lines += ["", "## What the fit cannot tell", "",
              "Only `M = M_RB + M_A` is identifiable from motion, not how it splits into rigid "
              "body and added mass. " + (
                  "The split uses the given mass, inertia and centre of gravity."
                  if rigid_body_given else
                  "None was given (`--mass`, `--inertia`, `--xg`): the file writes all of `M` "
                  "as rigid body (`m = m11`, `Iz = m33`, `xg = 0`), which changes nothing in "
                  "the dynamics.")]
    text = "\n".join(lines) + "\n"
    return text


def plot_prediction(record: Record, held_out: Record, prediction: Prediction,
                    out_png: Path, truth_prediction: Prediction | None = None) -> Path:
    """The held-out free run against the measured track, and the record's velocities."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 5))
    ax = axes[0]
    ax.plot(held_out.eta[:, 1], held_out.eta[:, 0], "k-", lw=2, label="measured")
    ax.plot(prediction.eta[:, 1], prediction.eta[:, 0], "C0--", label="identified, free run")
    if truth_prediction is not None:
        ax.plot(truth_prediction.eta[:, 1], truth_prediction.eta[:, 0], "C2:",
                label="known model, free run")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"held out {prediction.duration_s:.0f} s: position RMS "
                 f"{100 * prediction.position_rms_m:.1f} cm")
    ax.legend()
    ax = axes[1]
    for k, label in enumerate(("u [m/s]", "v [m/s]", "r [rad/s]")):
        ax.plot(record.t, record.nu[:, k], lw=0.8, label=label)
    ax.set_xlabel("t [s]")
    ax.set_title("body velocity of the manoeuvre")
    ax.legend()
    fig.tight_layout()
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    return out_png
