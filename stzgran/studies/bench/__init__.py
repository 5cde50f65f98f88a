"""``stzgran bench``: speed against accuracy of every H_stop method, and where each fails.

Three studies, all measured in one run on the same machine:

* **work-precision (H_stop)** — every method over a ladder of mesh sizes N and
  tolerances, at three angles (near the Coulomb angle Φ, mid-range, steep): the relative
  error of H_stop against the closed form and the wall time of one evaluation
  (:mod:`~stzgran.studies.bench.work_precision`, the ladders in
  :mod:`~stzgran.studies.bench.cases`, one evaluation in
  :mod:`~stzgran.studies.bench.adapters`);
* **work-precision (profile)** — the steady profile solver's surface velocity u(H) on
  uniform, graded and composite meshes, the error-controlled solver over an rtol ladder,
  the scipy solve_bvp peer over a tol ladder and the fixed-point baseline, against the
  independent reference stzgran.solvers.reference (:mod:`~stzgran.studies.bench.profile`),
  and the cost of one inner solve against N (:mod:`~stzgran.studies.bench.cost`);
* **stability** — each method's flow/jam verdict at single heights over a grid of θ and
  H/H_stop and over extreme parameter sets, against the exact verdict sign(A κ1(H) − 1),
  with status, iterations and time (:mod:`~stzgran.studies.bench.stability`, one verdict
  in :mod:`~stzgran.studies.bench.verdicts` under the time budget of
  :mod:`~stzgran.studies.bench.budget`).

:mod:`~stzgran.studies.bench.summary` turns the rows into the measured orders of
convergence, cost exponents, ratios against the straightforward baseline (dense kernel,
fixed-point iteration, bisection) at equal accuracy, and the which-method-when table;
:mod:`~stzgran.studies.bench.runner` runs it all and :mod:`~stzgran.studies.bench.output`
writes it.

Methods (``METHODS``, from :mod:`stzgran.thresholds.registry`): ``exact`` (closed form),
``exact-bisection`` (root finder on the exact κ1), ``linear`` (principal eigenvalue of the
discretised operator), ``nonlinear`` (Newton on the steady problem's amplitude b,
:mod:`stzgran.solvers.steady`), ``fixed-point`` (the baseline of
:mod:`stzgran.thresholds.fixed_point`) and ``dynamic`` (the time-dependent integrator's
verdict, :mod:`stzgran.thresholds.dynamic`).

Only the words (:mod:`~stzgran.studies.bench.vocabulary`) load with the package, so that
``stzgran bench --help`` lists the methods without numpy; every other name below loads
its module when first read.
"""

from stzgran.studies.bench.vocabulary import METHODS, VERDICT_METHODS, Outcome

#: Every other public name of the package → the submodule that defines it.
_REEXPORTS = {
    "adapters": ("HstopOutcome", "evaluate_hstop"),
    "budget": ("VERDICT_BUDGET_S", "time_budget"),
    "cases": ("Case", "check_bench_parameters", "hstop_cases", "profile_ladders",
              "profile_tolerance_ladders", "work_precision_angles", "MID_DEG",
              "PROFILE_HEIGHTS", "PROFILE_THETA"),
    "cost": ("cost_scaling", "COST_NS", "DENSE_COST_NS"),
    "machine": ("machine_description",),
    "output": ("summary_lines", "write_bench"),
    "profile": ("profile_work_precision",),
    "reference": ("exact_verdict", "hstop_reference", "profile_reference"),
    "runner": ("BenchResult", "count_tasks", "run_bench", "settings_description"),
    "stability": ("EXTREME_SETS", "StabilityPoint", "stability_map", "stability_points"),
    "summary": ("PROFILE_LADDERS", "convergence_order", "cost_exponent",
                "equal_accuracy_ratios", "stability_counts", "summarise"),
    "timing": ("Timed", "timed"),
    "verdicts": ("MethodVerdict", "method_verdict", "outcome"),
    "work_precision": ("hstop_work_precision",),
}
_HOME = {name: module for module, names in _REEXPORTS.items() for name in names}

__all__ = ["METHODS", "VERDICT_METHODS", "Outcome", *_HOME]


def __getattr__(name):
    """Load a re-exported name from its submodule on first use (PEP 562)."""
    if name not in _HOME:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from importlib import import_module

    value = getattr(import_module(f"{__name__}.{_HOME[name]}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_HOME))
