"""``usv tune``: gains for a vessel found by a multi-objective search (docs/tuning.md).

* :mod:`.spec`: the ``usv_tune`` section of a scenario file (budget, starts, conditions,
  search space) resolved into a :class:`~.spec.TuneSpec`;
* :mod:`.space`: the search space, derived from the laws' own parameter declarations;
* :mod:`.evaluate`: one start's closed loop and its scores (the work unit);
* :mod:`.search`: the Optuna study (storage, sampler, constraints, resume) and the choice;
* :mod:`.report`: ``tuned.yaml``, ``report.md``, ``trials.csv`` and the figures.
"""
