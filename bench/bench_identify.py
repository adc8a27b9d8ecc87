"""Benchmark of identification, end to end, for two vessels; prints JSON on stdout.

* **CyberShip II** (``B_completed``): ``usv excite config/scenarios/identify_cybership2.yaml``
  over DDS (lockstep, the lab's pose-only motion capture), the fit of the bag (the last 20 s
  held out), every coefficient against the truth, the held-out free run; then RBF-FTFOSMC on
  ``config/scenarios/lab_vessel_feasible.yaml`` (its actuators, the disturbance they hold)
  offline with the identified model as
  ``nominal_model`` against the true one: settling time and steady RMS (the target: the
  same settling time within 10 %).
* **The 60 kg box** (``config/vessels/box_60kg.yaml``, not CyberShip II): the documented
  sequence ``usv excite`` -> ``usv identify`` -> ``usv tune config/scenarios/box60.yaml`` ->
  ``usv experiment tuned.yaml``: the coefficients, the held-out free run, the tune's wall time
  and the steady tracking RMS (target: within 2 cm RMS).

Run from the repository root: ``.venv/bin/python bench/bench_identify.py [--quick]``
(``--quick``: 60 s manoeuvres, 10 s held out, ``usv tune --quick``; ``--part cybership2`` or
``box``: one vessel). Output folder ``runs/bench_identify`` (each part's folders overwritten).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

OUT = ROOT / "runs" / "bench_identify"
DOMAIN = 93
USV = [sys.executable, "-m", "usv_control.apps.cli"]


def _run(args: list[str], what: str) -> float:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(DOMAIN))
    start = time.perf_counter()
    proc = subprocess.run([*USV, *args], cwd=ROOT, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"{what} failed:\n{proc.stderr[-3000:]}")
    print(f"{what}: {time.perf_counter() - start:.1f} s", file=sys.stderr)
    return time.perf_counter() - start


def _identified(bag: Path, out: Path, truth: str, holdout_s: float) -> dict:
    from usv_control.bags.manoeuvre import record_from_bag
    from usv_control.studies.identification.fit import COEFFICIENTS, fit_model, true_theta
    from usv_control.studies.identification.validate import predict
    from usv_sim.parameters import parameter_set, write_vessel_file

    record, info = record_from_bag(bag)
    end = float(record.t[-1])
    fit = fit_model(record.between(0.0, end - holdout_s), out.stem)
    write_vessel_file(fit.params, out, "bench/bench_identify.py")
    held = record.between(end - holdout_s, end + 1.0)
    known = parameter_set(truth)
    mine, theirs = predict(fit.params, held), predict(known, held)
    true = true_theta(known)
    errors = {n: (None if t == 0.0 else float((x - t) / abs(t)))
              for n, x, t in zip(COEFFICIENTS, fit.theta, true)}
    return {"measurements": info["measurements"], "samples": info["samples"],
            "relative_error": errors,
            "max_abs_relative_error_mass_linear": max(
                abs(errors[n]) for n in ("m11", "m22", "m23", "m33", "X_u", "Y_v", "N_r")
                if errors[n] is not None),
            "absolute_error": {n: float(x - t) for n, x, t in zip(COEFFICIENTS, fit.theta, true)},
            "free_run_position_rms_m": mine.position_rms_m,
            "free_run_position_max_m": mine.position_max_m,
            "true_model_free_run_position_rms_m": theirs.position_rms_m}


def _experiment(scenario: Path, out: Path, nominal: str | None, controller: str) -> dict:
    doc = yaml.safe_load(scenario.read_text())
    if nominal is not None:
        doc["usv_controller"]["ros__parameters"]["nominal_model"] = nominal
    tmp = out.with_suffix(".yaml")
    tmp.write_text(yaml.safe_dump(doc, sort_keys=False))
    _run(["experiment", str(tmp), "--out", str(out), "--controllers", controller,
          "--no-ablations", "--no-plots"], f"usv experiment {tmp.name}")
    m = json.loads((out / "metrics.json").read_text())[controller]
    return {"settling_time_s": m.get("settling_time_s"), "rmse_position_m": m["rmse_position_m"],
            "rmse_heading_rad": m["rmse_heading_rad"]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--part", choices=("all", "cybership2", "box"), default="all",
                    help="run one vessel only")
    args = ap.parse_args()
    duration, holdout = (60.0, 10.0) if args.quick else (240.0, 20.0)
    OUT.mkdir(parents=True, exist_ok=True)
    result: dict = {"quick": args.quick, "manoeuvre_s": duration, "held_out_s": holdout}
    if args.part in ("all", "cybership2"):
        result["cybership2"] = _cybership2(duration, holdout)
    if args.part in ("all", "box"):
        result["box_60kg"] = _box(duration, holdout, args.quick)
    print(json.dumps(result, indent=2))
    return 0


def _cybership2(duration: float, holdout: float) -> dict:
    """Excite and identify CyberShip II; the lab lap with the identified and the true model."""
    for name in ("cs2", "lab_true", "lab_identified"):
        shutil.rmtree(OUT / name, ignore_errors=True)
    cs2 = OUT / "cs2"
    wall = _run(["excite", "config/scenarios/identify_cybership2.yaml", "--out", str(cs2),
                 "--duration", str(duration), "--domain", str(DOMAIN)], "usv excite (CS2)")
    ident = _identified(cs2 / "bag", cs2 / "cs2.yaml", "B_completed", holdout)
    ident["excite_wall_s"] = wall
    lab = ROOT / "config" / "scenarios" / "lab_vessel_feasible.yaml"
    true_run = _experiment(lab, OUT / "lab_true", None, "rbf_ftfosmc")
    ident_run = _experiment(lab, OUT / "lab_identified", str(cs2 / "cs2.yaml"), "rbf_ftfosmc")
    ts_true, ts_ident = true_run["settling_time_s"], ident_run["settling_time_s"]
    ident["lab_vessel_true_model"] = true_run
    ident["lab_vessel_identified_model"] = ident_run
    ident["settling_ratio_identified_to_true"] = (
        None if not (ts_true and ts_ident) else ts_ident / ts_true)
    return ident


def _box(duration: float, holdout: float, quick: bool) -> dict:
    """The 60 kg box: excite -> identify -> tune -> track (the documented sequence)."""
    box = OUT / "box60"
    shutil.rmtree(box, ignore_errors=True)
    runs_box = ROOT / "runs" / "box60"  # where config/scenarios/box60.yaml expects the model
    wall = _run(["excite", "config/scenarios/identify_box60.yaml", "--out", str(box),
                 "--duration", str(duration), "--domain", str(DOMAIN)], "usv excite (box)")
    boxed = _identified(box / "bag", box / "box60.yaml", "config/vessels/box_60kg.yaml",
                        holdout)
    boxed["excite_wall_s"] = wall
    runs_box.mkdir(parents=True, exist_ok=True)
    shutil.copy(box / "box60.yaml", runs_box / "box60.yaml")
    tune = box / "tune"
    boxed["tune_wall_s"] = _run(["tune", "config/scenarios/box60.yaml", "--out", str(tune),
                                 "--no-plots", *(["--quick"] if quick else [])],
                                "usv tune (box)")
    untuned = _experiment(ROOT / "config" / "scenarios" / "box60.yaml", box / "untuned",
                          None, "rbf_ftfosmc")
    tuned = _experiment(tune / "tuned.yaml", box / "tuned", None, "rbf_ftfosmc")
    boxed["track_default_gains"] = untuned
    boxed["track_tuned"] = tuned
    return boxed


if __name__ == "__main__":
    sys.exit(main())
