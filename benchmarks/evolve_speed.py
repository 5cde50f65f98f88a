"""Speed of ``stzgran evolve``: the default command, and the cost per step against N.

Prints
1. the wall time of the default command ``stzgran evolve`` (θ = 24°, H = 1.5,
   t_end = 1e4, --init steady, N = 256), median of 3 runs in fresh processes: the
   goal is < 10 s on the 2-core machine;
2. time per BDF step of the fast-ω formulation, whose Jacobian scipy forms by grouped
   finite differences on its block-tridiagonal sparsity (sparse LU, O(N)), against the
   same equations without the sparsity (a dense finite-difference Jacobian, dense LU),
   same problem (H = 1.5, uniform start, t_end = 1e4), both measured in this run
   (single-threaded BLAS), with their ratio and the fitted growth exponents;
3. the dynamic H_stop bisection at 24° (t_end = 1e4, N = 64);
4. one per-height run of the dynamic predicate (N = 64, t_end = 1e4) at 0.9 and 1.1 H_stop
   at 60° and 85° (paper set) and 60° and 70° (γ = 3, μ = 5, ℓ = 0.3), and whether the
   predicate refuses (μ tan θ > 15, e.g. 85° with γ = 3, μ = 5);
5. `evolve --lambda-init 0 --t-end 100` against `--lambda-init 2` (in process, defaults).

    python benchmarks/evolve_speed.py [--skip-sweep]
"""

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# Single-threaded BLAS for both Jacobians (and the command's subprocess): on a shared
# 2-core machine threaded dense LAPACK calls are slowed erratically by the other jobs.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from stzgran.solvers.thresholds import PREDICATE_N, dynamic_threshold
from stzgran.solvers import dynamics as dy  # noqa: E402
from stzgran.parameters import PAPER_PARAMETERS as P  # noqa: E402
from stzgran.model import hstop_exact
from stzgran.parameters import STZParameters  # noqa: E402
from stzgran.solvers.thresholds import dynamic_verdict  # noqa: E402
from stzgran.status import InputError  # noqa: E402
from stzgran.studies.evolve import run_evolve  # noqa: E402

STEEP = (("paper", P, 60.0), ("paper", P, 85.0), ("γ=3 μ=5 ℓ=0.3", STZParameters(
    gamma=3.0, mu=5.0, ell=0.3), 60.0), ("γ=3 μ=5 ℓ=0.3", STZParameters(
    gamma=3.0, mu=5.0, ell=0.3), 70.0), ("γ=3 μ=5 ℓ=0.3", STZParameters(
    gamma=3.0, mu=5.0, ell=0.3), 85.0))


def steep_runs():
    print("\nper-height dynamic predicate (N = 64, t_end = 1e4, uniform start)")
    for name, params, theta in STEEP:
        hs = float(hstop_exact(theta, params))
        for ratio in (0.9, 1.1):
            start = time.perf_counter()
            try:
                verdict, res = dynamic_verdict(theta, ratio * hs, params)
                said = f"{verdict.verdict}, {res.nsteps} steps"
            except InputError as exc:
                said = f"refused: {str(exc)[:60]}…"
            print(f"  {name:15s} θ = {theta:4g}°, H = {ratio:g} H_stop: "
                  f"{time.perf_counter() - start:6.2f} s, {said}")


def lambda_init_runs():
    seconds = {}
    for lam in (2.0, 0.0):
        run = run_evolve(24.0, 1.5, P, t_end=100.0, lambda_init=lam)
        seconds[lam] = run.wall_time_s
        print(f"  --lambda-init {lam:g} --t-end 100: {run.wall_time_s:.2f} s, "
              f"{run.result.nsteps} steps (with the spatial estimate), {run.verdict}")
    print(f"  ratio lambda-init 0 / 2: {seconds[0.0] / seconds[2.0]:.1f}× (docs/evolve.md: why)")

FAST_N = (64, 128, 256, 512, 1024, 2048)
DENSE_N = (64, 128, 256)
REPEATS = 3


def default_command():
    times = []
    for _ in range(REPEATS):
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            subprocess.run([sys.executable, "-m", "stzgran", "evolve", "--out", out],
                           cwd=ROOT, check=True, capture_output=True)
            times.append(time.perf_counter() - start)
    return float(np.median(times)), times


def fast_run(N):
    dyn = dy.LayerDynamics(24.0, 1.5, P, N=N)
    z0 = dyn.initial_state(*dy.initial_fields(dyn, "uniform")[:3])
    start = time.perf_counter()
    res = dy.evolve(dyn, z0, 1e4, n_out=2)
    elapsed = time.perf_counter() - start
    return elapsed, res.nsteps, res.nlu, dyn, z0


def dense_run(dyn, z0):
    """The same run without the Jacobian's sparsity: dense finite differences, dense LU."""
    start = time.perf_counter()
    sol = solve_ivp(dyn.fun, (0.0, 1e4), z0, method="BDF", rtol=dy.DEFAULT_RTOL,
                    atol=dy.DEFAULT_ATOL_REL * dyn.scales)
    elapsed = time.perf_counter() - start
    return elapsed, sol.t.size - 1, sol.nlu, sol.status


def main():
    steep_runs()
    print("\nevolve --lambda-init (θ = 24°, H = 1.5, N = 256)")
    lambda_init_runs()
    if "--skip-sweep" in sys.argv:
        return
    median, times = default_command()
    print(f"default command `stzgran evolve`: median {median:.2f} s wall over {REPEATS} runs "
          f"({', '.join(f'{t:.2f}' for t in times)}); goal < 10 s, "
          f"margin ×{10 / median:.1f}")
    print("\ncost per step (H = 1.5, θ = 24°, uniform start, t_end = 1e4, rtol = 1e-7)")
    print(f"{'N':>6} {'fast s':>8} {'steps':>6} {'LUs':>5} {'ms/step':>8} | "
          f"{'dense s':>8} {'steps':>6} {'LUs':>5} {'ms/step':>8} {'dense/fast':>10}")
    fast_ms, dense_ms = {}, {}
    for N in FAST_N:
        t_f, steps_f, lu_f, dyn, z0 = fast_run(N)
        fast_ms[N] = 1e3 * t_f / steps_f
        line = f"{N:6d} {t_f:8.3f} {steps_f:6d} {lu_f:5d} {fast_ms[N]:8.3f} | "
        if N in DENSE_N:
            t_d, steps_d, lu_d, status = dense_run(dyn, z0)
            dense_ms[N] = 1e3 * t_d / max(steps_d, 1)
            line += (f"{t_d:8.3f} {steps_d:6d} {lu_d:5d} {dense_ms[N]:8.3f} "
                     f"{t_d / t_f:10.1f}" + ("" if status == 0 else " (failed)"))
        print(line)
    big = [N for N in FAST_N if N >= 256]
    slope_f = np.polyfit(np.log(big), np.log([fast_ms[N] for N in big]), 1)[0]
    bigd = [N for N in DENSE_N if N >= 128]
    slope_d = np.polyfit(np.log(bigd), np.log([dense_ms[N] for N in bigd]), 1)[0]
    print(f"growth of the time per step with N: sparse N^{slope_f:.2f} (N ≥ 256), "
          f"dense N^{slope_d:.2f} (N ≥ 128)")

    start = time.perf_counter()
    thr = dynamic_threshold(24.0, P)
    elapsed = time.perf_counter() - start
    hs = float(hstop_exact(24.0, P))
    print(f"\ndynamic H_stop(24°), t_end = 1e4, N = {PREDICATE_N}: bracket "
          f"[{thr.bracket_lo:.5f}, {thr.bracket_hi:.5f}] ({thr.status}), exact {hs:.5f} "
          f"(band {100 * (thr.bracket_lo / hs - 1):+.2f} % … "
          f"{100 * (thr.bracket_hi / hs - 1):+.2f} %), "
          f"{thr.evaluations} integrations in {elapsed:.1f} s")


if __name__ == "__main__":
    main()
