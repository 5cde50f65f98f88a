"""Is the dynamic verdict ever wrong? A grid of cases around H_stop, several horizons.

For each parameter set, angle θ, fabric time ε0, height ratio H/H_stop and initial state,
one integration runs to 1e5 relaxation times; the verdict is then taken at the horizons
1e3, 1e4 and 1e5 relaxation times (from the same run, truncated). A verdict is wrong if
it says "flowing" below hstop_exact or "jammed" above it (the discrete threshold of the
mesh is within 1e-4 of the exact one at N = 48, far closer than the ratios tested).

Prints one line per case and a summary: wrong verdicts (must be 0) and how many were
undecided at each horizon.

    python benchmarks/evolve_verdict_study.py          # full grid (~3 min on 2 cores)
    python benchmarks/evolve_verdict_study.py --quick  # 24° only
    python benchmarks/evolve_verdict_study.py --flowing-transients  # the deep-decay bounds
"""

import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from stzgran.solvers import dynamics as dy  # noqa: E402
from stzgran.parameters import PAPER_PARAMETERS  # noqa: E402
from stzgran.model import hstop_exact
from stzgran.status import Verdict  # noqa: E402

PARAMETER_SETS = {"paper": PAPER_PARAMETERS,
                  "gamma5_mu2": PAPER_PARAMETERS.with_(gamma=5.0, mu=2.0)}
ANGLES = (19.0, 21.0, 24.0, 30.0, 40.0)
EPS0 = (0.01, 1.0, 100.0)
RATIOS = (0.97, 0.99, 0.997, 1.003, 1.01, 1.03, 1.1)
HORIZONS = (1e3, 1e4, 1e5)  # in relaxation times
N = 48


def truncated(result, t_end):
    """The result as if the integration had stopped at t_end (a sample time)."""
    keep = result.t_samples <= t_end * (1 + 1e-12)
    per_sample = {f.name: getattr(result, f.name)[keep]
                  for f in dataclasses.fields(result)
                  if isinstance(getattr(result, f.name), np.ndarray)
                  and getattr(result, f.name).shape[:1] == result.t_samples.shape}
    return dataclasses.replace(result, **per_sample)


def initial_states(dyn):
    states = {"uniform": dy.initial_fields(dyn, "uniform")[:3],
              "jammed": dy.initial_fields(dyn, "jammed")[:3]}
    states["steady"] = dy.initial_fields(dyn, "steady")[:3]
    return states


def run(quick=False, angles=None, eps0s=EPS0, ratios=RATIOS):
    """The grid (``quick``: the paper's set at 24° only; ``angles``, ``eps0s``,
    ``ratios`` narrow it further, as the fast test does). Returns (wrong, counts)."""
    angles = angles or ((24.0,) if quick else ANGLES)
    sets = {"paper": PARAMETER_SETS["paper"]} if quick else PARAMETER_SETS
    wrong, counts = [], {h: {v.value: 0 for v in Verdict} for h in HORIZONS}
    # Margins of the criteria: the steepest decay of a flowing layer and the largest
    # log-slope of a jamming one, after MIN_WINDOW_START relaxation times.
    flowing_min_q, jamming_max_q = (0.0, None), (-np.inf, None)
    start = time.perf_counter()
    for pname, base in sets.items():
        for theta in angles:
            for eps0 in eps0s:
                params = base.with_(eps0=eps0)
                hs = float(hstop_exact(theta, params))
                for ratio in ratios:
                    dyn = dy.LayerDynamics(theta, ratio * hs, params, N=N)
                    t_rel = dyn.relaxation_time
                    for name, fields in initial_states(dyn).items():
                        # Snap the horizons to sample times (20 per decade from t_end·1e-6).
                        t_max = max(HORIZONS) * t_rel
                        res = dy.evolve(dyn, dyn.initial_state(*fields), t_max, n_out=2)
                        late = ((res.t_samples >= dy.MIN_WINDOW_START * t_rel)
                                & res.resolved)
                        if late.any():
                            q = res.log_slope[late]
                            case = (pname, theta, eps0, ratio, name)
                            if ratio > 1 and q.min() < flowing_min_q[0]:
                                flowing_min_q = (float(q.min()), case)
                            if ratio < 1 and q.max() > jamming_max_q[0]:
                                jamming_max_q = (float(q.max()), case)
                        verdicts = []
                        for h in HORIZONS:
                            t_h = res.t_samples[np.argmin(np.abs(res.t_samples - h * t_rel))]
                            v = dy.classify_arrest(truncated(res, t_h)).verdict
                            counts[h][v] += 1
                            verdicts.append(v)
                            truth = Verdict.FLOWING if ratio > 1 else Verdict.JAMMED
                            if v != Verdict.UNDECIDED and v != truth:
                                wrong.append((pname, theta, eps0, ratio, name, h, v))
                        print(f"{pname:10s} θ={theta:4.1f} ε0={eps0:6g} H/Hs={ratio:5.3f} "
                              f"{name:8s} " + " ".join(f"{v:9s}" for v in verdicts),
                              flush=True)
    print(f"\n{time.perf_counter() - start:.0f} s; wrong verdicts: {len(wrong)}")
    for w in wrong:
        print("  WRONG", w)
    for h in HORIZONS:
        print(f"horizon {h:g} relaxation times: {counts[h]}")
    print(f"after {dy.MIN_WINDOW_START:g} relaxation times: steepest flowing-side q = "
          f"{flowing_min_q[0]:.3f} {flowing_min_q[1]}; largest jamming-side q = "
          f"{jamming_max_q[0]:.3f} {jamming_max_q[1]}")
    return wrong, counts


def flowing_transients(quick=False):
    """Early behaviour of layers above H_stop, t ∈ [1, 100] relaxation times.

    Returns the most negative log-slope q and the smallest ratio of u(H) to its running
    maximum seen there: the grounds of DEEP_WINDOW_START and DEEP_DECAY.
    """
    angles = (24.0,) if quick else ANGLES
    sets = {"paper": PARAMETER_SETS["paper"]} if quick else PARAMETER_SETS
    worst_q, worst_drop = (0.0, None), (1.0, None)
    for pname, base in sets.items():
        for theta in angles:
            for eps0 in EPS0:
                params = base.with_(eps0=eps0)
                hs = float(hstop_exact(theta, params))
                for ratio in (1.001, 1.003, 1.01, 1.03, 1.1, 1.5, 3.0):
                    dyn = dy.LayerDynamics(theta, ratio * hs, params, N=N)
                    for name, fields in initial_states(dyn).items():
                        res = dy.evolve(dyn, dyn.initial_state(*fields),
                                        1e3 * dyn.relaxation_time, n_out=2)
                        t = res.t_samples / dyn.relaxation_time
                        u = np.abs(res.surface_velocity)
                        late = t >= dy.DEEP_WINDOW_START
                        drop = float((u / np.maximum.accumulate(u))[late].min())
                        q = float(res.log_slope[late & (t <= dy.MIN_WINDOW_START)].min())
                        case = (pname, theta, eps0, ratio, name)
                        if q < worst_q[0]:
                            worst_q = (q, case)
                        if drop < worst_drop[0]:
                            worst_drop = (drop, case)
    print(f"flowing side, t in [{dy.DEEP_WINDOW_START:g}, {dy.MIN_WINDOW_START:g}] "
          f"relaxation times: min q = {worst_q[0]:.3f} {worst_q[1]}; t ≥ "
          f"{dy.DEEP_WINDOW_START:g}: min u/running max = {worst_drop[0]:.2g} {worst_drop[1]}")
    return worst_q[0], worst_drop[0]


if __name__ == "__main__":
    quick = "--quick" in sys.argv
    if "--flowing-transients" in sys.argv:
        flowing_transients(quick)
    else:
        run(quick)
