"""Speed of the steady profile solver: scaling in N and the default command.

Prints:

1. solve time of one nonlocal profile (θ = 24°, H = 10, composite mesh) for N from 10^3
   to 10^5 (best of several runs), Newton iterations, and the fitted exponent of time
   against N (goal: ≤ 1.2);
2. the compute time of the default command's four profiles (H = 5, 10, 20, 40, the
   error-controlled solver at rtol 1e-6) in process (goal: well under 0.2 s), and the
   whole command's wall time in a fresh
   interpreter next to the bare ``python -m stzgran --help`` import floor.

The comparison with the peer a user would write (scipy's ``solve_bvp``) at equal accuracy
is ``benchmarks/profile_peer.py``.

Run from the repository root: ``python benchmarks/profile_speed.py`` (~1 min). The
machine's BLAS thread count matters for the largest N (the banded LU is memory-bound):
the script reports OPENBLAS_NUM_THREADS as found.
"""

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from stzgran.status import Status  # noqa: E402
from stzgran.solvers import steady  # noqa: E402
from stzgran.parameters import STZParameters  # noqa: E402

THETA = 24.0
SCALING_H = 10.0
SCALING_NS = (1000, 2000, 5000, 10000, 20000, 50000, 100000)
DEFAULT_HEIGHTS = (5.0, 10.0, 20.0, 40.0)
EXPONENT_GOAL = 1.2
DEFAULT_GOAL_S = 0.2
SUBPROCESS_RUNS = 5


def best_time(func, runs):
    times = []
    out = None
    for _ in range(runs):
        t0 = time.perf_counter()
        out = func()
        times.append(time.perf_counter() - t0)
    return min(times), out


def scaling(params):
    print(f"1. one profile, θ = {THETA}°, H = {SCALING_H}, composite mesh "
          f"(OPENBLAS_NUM_THREADS = {os.environ.get('OPENBLAS_NUM_THREADS', 'unset')})")
    print(f"   {'N':>7s} {'time (ms)':>10s} {'Newton its':>11s} {'ms/iteration':>13s}"
          f" {'µs/(N·its)':>11s}")
    times = []
    for N in SCALING_NS:
        runs = 9 if N <= 10000 else 5
        t, prof = best_time(lambda: steady.steady_profile(THETA, SCALING_H, params, N), runs)
        assert prof.status == Status.CONVERGED, prof.message
        times.append(t)
        its = max(prof.iterations, 1)
        print(f"   {N:7d} {1e3 * t:10.2f} {prof.iterations:11d} {1e3 * t / its:13.2f}"
              f" {1e6 * t / (N * its):11.3f}")
    exponent = np.polyfit(np.log(SCALING_NS), np.log(times), 1)[0]
    print(f"   fitted exponent (time ∝ N^k, N = 10^3 … 10^5): k = {exponent:.3f} "
          f"(goal ≤ {EXPONENT_GOAL}) -> {'met' if exponent <= EXPONENT_GOAL else 'NOT met'}")
    return exponent


def default_command(params):
    from stzgran.solvers.steady import DEFAULT_RTOL, controlled_profile

    def four():
        return [controlled_profile(THETA, H, params, DEFAULT_RTOL) for H in DEFAULT_HEIGHTS]

    t0 = time.perf_counter()
    four()
    cold = time.perf_counter() - t0
    warm = statistics.median(best_time(four, 1)[0] for _ in range(15))
    print(f"\n2. default command's four profiles (error-controlled, rtol {DEFAULT_RTOL:g}): "
          f"{1e3 * cold:.1f} ms first call, "
          f"{1e3 * warm:.1f} ms median afterwards (goal: well under "
          f"{1e3 * DEFAULT_GOAL_S:.0f} ms)")

    def wall(cmd):
        times = []
        for _ in range(SUBPROCESS_RUNS):
            t = time.perf_counter()
            subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True)
            times.append(time.perf_counter() - t)
        return statistics.median(times)

    with tempfile.TemporaryDirectory() as tmp:
        whole = wall([sys.executable, "-m", "stzgran", "profile", "--out", tmp, "--quiet"])
    floor = wall([sys.executable, "-m", "stzgran", "--help"])
    imports = wall([sys.executable, "-c", "import numpy, scipy.linalg, pandas, matplotlib; "
                    "matplotlib.use('Agg'); import matplotlib.pyplot"])
    print(f"   whole `python -m stzgran profile` in a fresh interpreter: {whole:.2f} s median "
          f"of {SUBPROCESS_RUNS}; `python -m stzgran --help`: {floor:.2f} s; importing numpy, "
          f"scipy, pandas, matplotlib alone: {imports:.2f} s")
    return cold, warm


def main():
    params = STZParameters()
    scaling(params)
    default_command(params)


if __name__ == "__main__":
    main()
