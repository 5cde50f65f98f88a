"""Speed and accuracy of ``stzgran hstop``, and why its linear method keeps its own
eigen-solver, in one run.

Prints:

1. compute time of the default sweep (29 angles, 18:32:0.5, method exact) and of the
   other methods (exact-bisection, linear, nonlinear) on the same sweep (goal: well under
   0.1 s for the default);
2. wall time of the whole command, CSV + PNG + JSON included, in a fresh interpreter
   (goal: under 2.5 s), and the default command against importing the libraries a naive
   command would load at start (numpy, scipy.optimize, scipy.linalg, pandas, click,
   matplotlib.pyplot), minimum of 5 runs each (goal: ratio ≤ 1.0: the default command
   loads neither scipy nor pandas);
3. accuracy of every method against the closed form over θ = Φ + 0.2° … 60°, for the
   paper's parameters and three other sets (goal: 1e-6; the default 1e-8), and the linear
   method's error against its mesh with and without Richardson extrapolation;
4. the linear method's eigen-solver (inverse + Rayleigh-quotient iteration, one O(N)
   tridiagonal LAPACK solve a step, ``principal_eigenpair``) against scipy's
   ``scipy.sparse.linalg.eigsh`` in shift-invert mode and scipy.linalg.eigh on the dense
   pencil: time per eigenvalue and relative difference from the closed-form ν of the
   continuous problem's discretisation error, at H/ℓ from 1e-4 to 1e5.

Run from the repository root: ``python benchmarks/hstop_speed.py`` (about a minute;
``--quick`` skips section 2; ``--startup`` runs only the start-up ratio).
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from stzgran.solvers.mesh import uniform_mesh
from stzgran.solvers.thresholds import (  # noqa: E402
    LinearPredicate, discrete_nu, find_threshold, hstop_sweep, principal_eigenpair, robin_pencil,
    theta_grid,
)
from stzgran.parameters import STZParameters  # noqa: E402
from stzgran.studies.bench import hstop_reference as bench_reference  # noqa: E402
from stzgran.model import coulomb_angle, hstop_exact, linear_gain

PAPER = STZParameters()
OTHERS = {
    "gamma=5 mu=2 ell=1.5": STZParameters(gamma=5.0, mu=2.0, ell=1.5),
    "gamma=2 mu=1 ell=0.3": STZParameters(gamma=2.0, mu=1.0, ell=0.3),
    "gamma=20 mu=0.5 ell=5": STZParameters(gamma=20.0, mu=0.5, ell=5.0),
}
#: Repeats for the in-process timings (the minimum is reported: least disturbed by the
#: other processes sharing the 2-core machine).
REPEATS = 20
#: Whole-command runs (fresh interpreter each).
COMMAND_RUNS = 5
#: What a command importing every library at start would pay (the yardstick of the
#: start-up ratio).
HEAVY_IMPORTS = "import numpy, scipy.optimize, scipy.linalg, pandas, click, matplotlib.pyplot"

def timed(fn, repeats=REPEATS):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), statistics.median(times), out


def section(title):
    print()
    print(title)
    print("-" * len(title))


def hstop_reference(thetas, p):
    """H_stop from the closed form in 40-digit arithmetic (mpmath) where available, the
    reference that measures the double-precision closed form's own rounding (shared with
    ``stzgran bench``: stzgran.studies.bench.hstop_reference)."""
    pairs = [bench_reference(float(t), p) for t in np.atleast_1d(thetas)]
    return np.array([v for v, _ in pairs]), pairs[0][1]


# ----------------------------------------------------------------------------- sections
def default_sweep():
    section("1. Default sweep, 29 angles 18:32:0.5 (compute only, in process)")
    grid = theta_grid(18.0, 32.0, 0.5)
    rows = {}
    for method in ("exact", "exact-bisection", "linear", "nonlinear"):
        repeats = {"linear": 5, "nonlinear": 3}.get(method, REPEATS)
        best, median, res = timed(lambda: hstop_sweep(grid, PAPER, method), repeats)
        evals = sum(r.evaluations for r in res)
        rows[method] = best
        print(f"  {method:16s} best {best * 1e3:9.3f} ms  median {median * 1e3:9.3f} ms  "
              f"({evals} predicate evaluations, {evals / len(grid):.1f} per angle)")
    return grid, rows


def whole_command():
    section(f"2. Whole command in a fresh interpreter ({COMMAND_RUNS} runs each)")
    root = Path(__file__).resolve().parents[1]
    out = {}
    for extra in ([], ["--method", "linear"], ["--method", "nonlinear"]):
        walls, cpus = [], []
        for _ in range(COMMAND_RUNS):
            with tempfile.TemporaryDirectory() as tmp:
                before = resource.getrusage(resource.RUSAGE_CHILDREN)
                t0 = time.perf_counter()
                subprocess.run([sys.executable, "-m", "stzgran", "hstop", "--quiet",
                                "--out", tmp, *extra], cwd=root, check=True,
                               capture_output=True)
                walls.append(time.perf_counter() - t0)
                after = resource.getrusage(resource.RUSAGE_CHILDREN)
                cpus.append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
        label = "stzgran hstop " + " ".join(extra) if extra else "stzgran hstop (default)"
        print(f"  {label:36s} wall min {min(walls):.3f} s  median "
              f"{statistics.median(walls):.3f} s  max {max(walls):.3f} s;  CPU median "
              f"{statistics.median(cpus):.3f} s")
        out[label] = walls
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "pass"], check=True)
    print(f"  (bare python start-up: {time.perf_counter() - t0:.3f} s; wall ≫ CPU means the "
          f"cores were busy with other work: load average {os.getloadavg()[0]:.1f} on "
          f"{os.cpu_count()} cores)")
    return out


def _min_wall(cmd, runs=COMMAND_RUNS) -> float:
    """Least wall time of ``runs`` runs of ``cmd`` (the least disturbed by other work)."""
    root = Path(__file__).resolve().parents[1]
    walls = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(cmd, cwd=root, check=True, capture_output=True)
        walls.append(time.perf_counter() - t0)
    return min(walls)


def startup_ratio():
    section(f"2b. Default command against the heavy imports (min of {COMMAND_RUNS} runs)")
    with tempfile.TemporaryDirectory() as tmp:
        command = _min_wall([sys.executable, "-m", "stzgran", "hstop", "--quiet", "--out",
                             tmp])
    heavy = _min_wall([sys.executable, "-c", HEAVY_IMPORTS])
    print(f"  stzgran hstop --quiet --out DIR   {command:.3f} s")
    print(f"  python -c \"{HEAVY_IMPORTS}\"   {heavy:.3f} s")
    print(f"  ratio {command / heavy:.2f} (goal ≤ 1.0)")
    return command, heavy


def accuracy():
    section("3. Accuracy against the closed form, θ = Φ + 0.2° … 60°")
    sets = {"paper (gamma=10.23 mu=0.98 ell=0.99)": PAPER, **OTHERS}
    worst = {}
    for name, p in sets.items():
        phi = coulomb_angle(p)
        thetas = np.concatenate([[phi + 0.2, phi + 0.5], np.arange(math.ceil(phi), 60.001, 1.0)])
        exact, reference = hstop_reference(thetas, p)
        if name.startswith("paper"):
            print(f"  reference: {reference}")
        print(f"  {name}: Φ = {phi:.4f}°, {thetas.size} angles, H_stop from "
              f"{exact.max():.4g} to {exact.min():.4g} (unit of ℓ)")
        for method in ("exact", "exact-bisection", "linear", "nonlinear"):
            res = hstop_sweep(thetas, p, method)
            err = np.array([abs(r.hstop / e - 1) for r, e in zip(res, exact)])
            est = np.array([r.rel_error_estimate for r in res])
            covered = bool(np.all(err <= est))
            worst[method] = max(worst.get(method, 0.0), err.max())
            print(f"    {method:16s} max rel. error {err.max():.2e}  (at θ = "
                  f"{thetas[err.argmax()]:.2f}°)  max estimate {est.max():.2e}  "
                  f"estimate ≥ error everywhere: {covered}")
    print("  worst over all sets: " + ", ".join(f"{m} {e:.2e}" for m, e in worst.items()))

    print("\n  Linear method against its mesh (paper parameters, θ = Φ + 0.2° and 24°):")
    phi = coulomb_angle(PAPER)
    for theta in (phi + 0.2, 24.0):
        excess = float(linear_gain(math.tan(math.radians(theta)), PAPER)) - 1
        exact = hstop_exact(theta, PAPER)
        line = []
        for N in (25, 50, 100, 200, 400):
            raw = find_threshold(lambda H: excess - discrete_nu(H, PAPER.ell, N), PAPER.ell,
                                 1e-13).hstop
            rich = find_threshold(LinearPredicate(excess, PAPER.ell, N), PAPER.ell,
                                  1e-13).hstop
            line.append((N, abs(raw / exact - 1), abs(rich / exact - 1)))
        print(f"    θ = {theta:.4f}°:  N: raw error / Richardson (N, 2N) error")
        for N, e_raw, e_rich in line:
            print(f"      N = {N:4d}: {e_raw:.3e} / {e_rich:.3e}")
        raw_orders = [math.log2(line[i][1] / line[i + 1][1]) for i in range(len(line) - 1)]
        print("      observed orders (raw): " + ", ".join(f"{o:.2f}" for o in raw_orders))
    return worst


def eigen_solvers():
    section("4. The linear method's eigen-solver against scipy's (N = 200 and 400)")
    import scipy.linalg
    import scipy.sparse
    import scipy.sparse.linalg
    from scipy.optimize import brentq

    ell = PAPER.ell
    for H in (1e-4, 1.74, 1e3, 1e5):
        beta = H / (2 * ell)     # the exact ν: x tan x = H/(2ℓ), ν = (2xℓ/H)²
        x = brentq(lambda x: x * math.sin(x) - beta * math.cos(x), 0.0, math.pi / 2,
                   xtol=1e-300, rtol=1e-15)
        exact = (2 * x * ell / H) ** 2
        for N in (200, 400):
            mesh = uniform_mesh(H, N)
            (s_off, s_diag), (m_off, m_diag) = robin_pencil(mesh, ell)
            S = scipy.sparse.diags([s_off, s_diag, s_off], [-1, 0, 1], format="csc")
            M = scipy.sparse.diags([m_off, m_diag, m_off], [-1, 0, 1], format="csc")
            own = timed(lambda: principal_eigenpair(mesh, ell)[0], 20)
            arpack = timed(lambda: scipy.sparse.linalg.eigsh(
                S, k=1, M=M, sigma=0, which="LM", v0=np.ones(N + 1))[0][0], 20)
            dense = timed(lambda: scipy.linalg.eigh(
                S.toarray(), M.toarray(), eigvals_only=True, subset_by_index=[0, 0])[0], 5)
            print(f"  H/ℓ = {H / ell:8.3g}, N = {N}: own {own[0] * 1e3:6.3f} ms, eigsh "
                  f"{arpack[0] * 1e3:6.3f} ms, dense eigh {dense[0] * 1e3:6.3f} ms; ν_h/ν − 1 "
                  f"= {own[2] / exact - 1:.3e} (own), eigsh − own {arpack[2] / own[2] - 1:+.1e}, "
                  f"dense − own {dense[2] / own[2] - 1:+.1e}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the whole-command runs")
    parser.add_argument("--startup", action="store_true",
                        help="only the start-up ratio of the default command")
    args = parser.parse_args()
    if args.startup:
        startup_ratio()
        return
    print(f"python {sys.version.split()[0]}, numpy {np.__version__}; "
          f"Φ = {coulomb_angle(PAPER):.6f}° for the paper's parameters")
    default_sweep()
    if not args.quick:
        whole_command()
        startup_ratio()
    accuracy()
    eigen_solvers()


if __name__ == "__main__":
    main()
