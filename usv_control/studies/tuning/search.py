"""The search of a tune: an Optuna study with three objectives and three constraints.

Every trial runs the law, with the gains the sampler proposes, from the same seeded starts
(common random numbers: :attr:`TuneSpec.search_starts`) through an executor (local processes
or Dask), and scores it (:func:`trial_scores`):

* objectives, all minimised: the mean settling ratio over the starts (a start that never
  settles counts with its censored ratio), the mean total variation of the commands, the
  mean energy;
* constraints, passed to the sampler as constraints (``<= 0`` is feasible), not folded into a
  penalty: the number of starts that diverged, the number that did not settle, the largest
  command beyond its limit.

The study lives in an RDB storage (an SQLite file in the output folder by default), so the
same command resumes where an interrupted tune stopped, and other machines can join through a
shared database; a heartbeat marks the trial of a killed process as failed. The file's own
gains are the first trial. :func:`choose` then picks one point of the feasible Pareto front
(docs/tuning.md#the-choice).
"""

from __future__ import annotations

import math
import sys
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from usv_control.params import ParamError
from usv_control.studies.progress import clock_text
from usv_control.studies.tuning.evaluate import StartScore, Unit, Vessel, evaluate_start
from usv_control.studies.tuning.space import Dimension, values_of
from usv_control.studies.tuning.spec import Start, TuneSpec

__all__ = ["OBJECTIVES", "TrialScores", "choose", "completed", "constraints_of", "open_study",
           "CONSTRAINTS", "pareto_front", "run_search", "score_config", "suggest", "trial_scores",
           "tune_evaluator", "vessel_of"]

#: Objective names, in the order of the study's values.
OBJECTIVES = ("settling_ratio", "total_variation", "energy_n2s")
#: What a trial that ran nothing scores (finite: Optuna refuses NaN, and inf breaks TPE).
WORST = 1e9
#: Heartbeat of a running trial, and the silence after which it counts as failed [s].
HEARTBEAT_S, GRACE_S = 10, 30


@dataclass(frozen=True)
class TrialScores:
    """The aggregate of one gain setting over a set of starts.

    Attributes:
        values: ``(settling ratio, total variation, energy)``, the means over the starts.
        constraints: ``(diverged, not settled, excess)``; all ``<= 0``: feasible.
        settled: Starts that settled.
        count: Starts run.
        median_ratio: Median settling ratio (censored ones included).
        worst_ratio: Largest settling ratio of the settled starts (NaN if none).
        settling_s: Per start [s] (inf: not settled).
        ratios: Per start.
    """

    values: tuple[float, float, float]
    constraints: tuple[float, float, float]
    settled: int
    count: int
    median_ratio: float
    worst_ratio: float
    settling_s: tuple[float, ...]
    ratios: tuple[float, ...]

    @property
    def feasible(self) -> bool:
        """No start diverged, every start settled, no command beyond its limit."""
        return all(c <= 0.0 for c in self.constraints)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], values: Sequence[float]) -> TrialScores:
        """The inverse of :meth:`as_dict` (``values``: the trial's objective values)."""
        def num(x: float | None) -> float:
            return math.inf if x is None else float(x)
        c = d["constraints"]
        return cls(values=tuple(values),  # type: ignore[arg-type]
                   constraints=(c["diverged"], c["not_settled"], c["excess"]),
                   settled=d["settled"], count=d["count"], median_ratio=num(d["median_ratio"]),
                   worst_ratio=math.nan if d["worst_ratio"] is None else float(d["worst_ratio"]),
                   settling_s=tuple(map(num, d["settling_s"])), ratios=tuple(map(num, d["ratios"])))

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (inf as None)."""
        def clean(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None
        return {"values": dict(zip(OBJECTIVES, map(clean, self.values))),
                "constraints": {"diverged": self.constraints[0],
                                "not_settled": self.constraints[1],
                                "excess": self.constraints[2]},
                "settled": self.settled, "count": self.count,
                "median_ratio": clean(self.median_ratio), "worst_ratio": clean(self.worst_ratio),
                "settling_s": [clean(x) for x in self.settling_s],
                "ratios": [clean(x) for x in self.ratios]}


def trial_scores(scores: Sequence[StartScore]) -> TrialScores:
    """Aggregate the runs of one setting (see the module docstring)."""
    ratios = np.array([s.ratio for s in scores], dtype=float)
    alive = [s for s in scores if not s.diverged]

    def mean(values: list[float]) -> float:
        finite = [v for v in values if math.isfinite(v)]
        return float(np.mean(finite)) if finite else WORST

    diverged = sum(s.diverged for s in scores)
    settled = sum(s.settled for s in scores)
    settled_ratios = [s.ratio for s in scores if s.settled]
    return TrialScores(
        values=(min(float(ratios.mean()), WORST), mean([s.total_variation for s in alive]),
                mean([s.energy for s in alive])),
        constraints=(float(diverged), float(len(scores) - settled - diverged),
                     float(max((s.excess for s in scores), default=0.0))),
        settled=settled, count=len(scores), median_ratio=float(np.median(ratios)),
        worst_ratio=float(max(settled_ratios)) if settled_ratios else math.nan,
        settling_s=tuple(s.settling_s for s in scores), ratios=tuple(map(float, ratios)))


def vessel_of(spec: TuneSpec) -> Vessel:
    """The fixed part of every run of ``spec``."""
    sim = spec.scenario.simulator
    st = spec.settings
    return Vessel(sim.parameter_set, sim.step_s, spec.reference, spec.control_period_s,
                  st.duration_s, st.hold_s, st.position_band_m, st.heading_band_rad,
                  spec.actuators, spec.allocator, spec.allocator_actuators, spec.command_limit,
                  spec.sensor, spec.observer)


def score_config(spec: TuneSpec, values: Mapping[str, Any], starts: Sequence[Start],
                 minimum_times: Sequence[float | None], run: Callable, label: str = ""
                 ) -> tuple[TrialScores, list[StartScore]]:
    """Run the law with ``values`` from every start (through ``run``) and aggregate.

    Args:
        spec: The tune.
        values: Controller overrides (dotted names).
        starts: The starts.
        minimum_times: Per start [s] (None: unknown).
        run: ``run(fn, units) -> results`` (an executor's ``run``).
        label: Prefix of the units' labels.

    Raises:
        ParamError: If ``values`` make no valid configuration.
    """
    config = spec.controller(values)
    vessel = vessel_of(spec)
    units = [Unit(vessel, config, s, t, f"{label}start {s.index}")
             for s, t in zip(starts, minimum_times)]
    scores = list(run(evaluate_start, units))
    return trial_scores(scores), scores


def suggest(trial: Any, dim: Dimension) -> Any:
    """Ask ``trial`` (an Optuna trial) for the value of ``dim``."""
    if dim.kind == "categorical":
        return trial.suggest_categorical(dim.name, list(dim.choices))
    if dim.kind == "int":
        return trial.suggest_int(dim.name, int(dim.low), int(dim.high), log=dim.log)
    return trial.suggest_float(dim.name, dim.low, dim.high, log=dim.log)


#: Names of the constraints a trial stores (``Trial.set_constraint``).
CONSTRAINTS = ("diverged", "not_settled", "excess")


def constraints_of(trial: Any) -> Sequence[float]:
    """The constraints a trial stored (a trial without them counts as infeasible)."""
    stored = trial.constraints  # {name: value} (Optuna 5), or a sequence
    if isinstance(stored, Mapping):
        stored = [stored[name] for name in CONSTRAINTS if name in stored]
    return tuple(float(x) for x in stored) if stored else (1.0,) * len(CONSTRAINTS)


def _set_constraints(trial: Any, values: Sequence[float]) -> None:
    for name, value in zip(CONSTRAINTS, values):
        trial.set_constraint(name, float(value))


def open_study(name: str, storage_url: str, seed: int, trials: int):
    """Create or load study ``name`` in ``storage_url`` (Optuna RDB storage).

    The sampler is TPE, seeded, with ``min(10, trials / 4)`` random start-up trials; it
    reads the constraints each trial stores (``Trial.set_constraint``).
    """
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    with warnings.catch_warnings():  # the heartbeat is marked experimental; it is what we need
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        storage = optuna.storages.RDBStorage(
            storage_url, heartbeat_interval=HEARTBEAT_S, grace_period=GRACE_S,
            engine_kwargs={"connect_args": {"timeout": 60}} if storage_url.startswith("sqlite")
            else None)
    sampler = optuna.samplers.TPESampler(seed=seed,
                                         n_startup_trials=max(1, min(10, trials // 4)))
    return optuna.create_study(storage=storage, sampler=sampler, study_name=name,
                               directions=["minimize"] * len(OBJECTIVES), load_if_exists=True)


def completed(study) -> list:
    """The study's completed trials."""
    import optuna

    return study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))


def run_search(study, space: Sequence[Dimension], trials: int,
               evaluate: Callable[[dict[str, Any], str], TrialScores],
               smoothness_weight: float = 0.05, stream=sys.stderr, name: str = "") -> None:
    """Run trials until ``study`` holds ``trials`` completed ones.

    The first trial of a new study is the starting values of ``space``; a resumed study
    goes on from its stored trials.

    Args:
        study: From :func:`open_study`.
        space: The searched dimensions.
        trials: Completed trials to reach.
        evaluate: ``evaluate(values, label)``: the scores of one setting (``values`` typed
            as their declarations); raises :class:`ParamError` for a refused combination.
        smoothness_weight: Of :func:`choose` (for the progress lines).
        stream: Progress lines (one per trial).
        name: For the lines.
    """
    import optuna

    if not study.get_trials(deepcopy=False):
        study.enqueue_trial({d.name: d.clipped(d.initial) for d in space},
                            user_attrs={"origin": "starting values"})
    done0 = len(completed(study))
    if done0 >= trials:
        print(f"tune {name}: {done0} of {trials} trials already done", file=stream)
        return
    print(f"tune {name}: {done0} of {trials} trials done, {trials - done0} to run; space "
          + ", ".join(d.describe() for d in space), file=stream, flush=True)
    t0 = time.perf_counter()

    def objective(trial) -> tuple[float, ...]:
        params = {d.name: suggest(trial, d) for d in space}
        try:
            scores = evaluate(values_of(params, space), f"trial {trial.number} ")
        except ParamError as exc:  # a combination the law refuses (a cross-field rule)
            _set_constraints(trial, (1.0, 1.0, 1.0))
            trial.set_user_attr("refused", str(exc))
            return (WORST,) * len(OBJECTIVES)
        _set_constraints(trial, scores.constraints)
        trial.set_user_attr("scores", scores.as_dict())
        return scores.values

    def report(study, trial) -> None:
        done = len(completed(study))
        elapsed = time.perf_counter() - t0
        rate = elapsed / max(1, done - done0)
        scores = trial.user_attrs.get("scores")
        what = trial.user_attrs.get("refused") or (
            f"ratio {scores['values']['settling_ratio']:.3g} ({scores['settled']}/"
            f"{scores['count']} settled), total variation "
            f"{scores['values']['total_variation']:.3g}, energy "
            f"{scores['values']['energy_n2s']:.3g} N^2 s" if scores else str(trial.state))
        best = choose(study, smoothness_weight)
        best_text = (f"chosen so far #{best.number} ratio {best.values[0]:.3g}"
                     if best is not None else "no feasible trial yet")
        print(f"[trial {trial.number}, {done}/{trials}] {what} | {best_text} | elapsed "
              f"{clock_text(elapsed)}, ETA {clock_text(rate * max(0, trials - done))}", file=stream,
              flush=True)

    study.optimize(objective, n_trials=3 * trials, callbacks=[
        report, optuna.study.MaxTrialsCallback(trials, states=(
            optuna.trial.TrialState.COMPLETE,))])


def tune_evaluator(spec: TuneSpec, run: Callable, minimum_times: Sequence[float | None]
                   ) -> Callable[[dict[str, Any], str], TrialScores]:
    """The evaluation of a trial of ``spec``: the law from every search start."""
    def evaluate(values: dict[str, Any], label: str) -> TrialScores:
        return score_config(spec, values, spec.search_starts, minimum_times, run, label)[0]
    return evaluate


def pareto_front(trials: Sequence) -> list:
    """The feasible completed trials that no other feasible one dominates (all minimised)."""
    feasible = [t for t in trials if t.values is not None
                and all(c <= 0.0 for c in constraints_of(t))]
    front = []
    for t in feasible:
        dominated = any(all(o <= v for o, v in zip(other.values, t.values))
                        and any(o < v for o, v in zip(other.values, t.values))
                        for other in feasible if other is not t)
        if not dominated:
            front.append(t)
    return sorted(front, key=lambda t: tuple(t.values))


def choose(study_or_trials, smoothness_weight: float = 0.05):
    """The chosen trial of the feasible Pareto front (None without a feasible trial).

    Settling first (what the tune is for): the trials whose mean settling ratio is within
    ``smoothness_weight`` (a fraction) of the front's best count as equally fast; of those the
    smoothest (least total variation) is chosen, then the least energy.
    """
    trials = (completed(study_or_trials) if hasattr(study_or_trials, "get_trials")
              else list(study_or_trials))
    front = pareto_front(trials)
    if not front:
        return None
    best = min(t.values[0] for t in front)
    near = [t for t in front if t.values[0] <= best * (1.0 + smoothness_weight)]
    return min(near, key=lambda t: (t.values[1], t.values[2], t.number))


