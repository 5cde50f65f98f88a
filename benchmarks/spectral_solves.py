"""The spectral Newton's linear solves and steps: what the docs quote about them.

Prints, for ``stzgran.solvers.steady.spectral`` and ``spectral_linear``:

1. the time of one Newton step's linear solve, banded-and-bordered against the dense LU
   of the same matrix, for the layouts of θ = 24°, H = 10, 20, 40 at degrees 12 … 32 per
   element (best of 5 × 100 calls, single-threaded BLAS);
2. the Newton steps (relative max-norm) of every level at rtol 1e-3 (the peer benchmark's
   cheapest setting) and 1e-10, H = 5 … 40, and each step over the previous one squared
   (the first level starts from the closed-form guess, later ones interpolated);
3. whole solves of the thick layers near Φ (18°, 20 and 10³ H_stop, rtol 1e-8): CPU time
   with the banded steps and with every step forced dense;
4. ``--cancellation``: over the 204 layers of ``benchmarks/error_control.py`` at rtol 1e-6,
   the bordering's cancellation ‖A⁻¹c d_b‖/‖d‖ (median and max per H/H_stop) and how many
   levels fell back on the dense LU (a few minutes).

Run from the repository root: ``python benchmarks/spectral_solves.py [--cancellation]``.
"""

import math
import os
import sys
import time
import timeit
from pathlib import Path

# Single-threaded BLAS, so that the timings compare algorithms (set before numpy loads).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from stzgran.discretisation.elements import element_layout  # noqa: E402
from stzgran.model.stz import hstop_exact  # noqa: E402
from stzgran.parameters import STZParameters  # noqa: E402
from stzgran.solvers.steady import spectral, spectral_linear  # noqa: E402
from stzgran.solvers.steady.adaptive import SCALARS, controlled_profile  # noqa: E402
from stzgran.solvers.steady.local_model import decay_length  # noqa: E402

PAPER = STZParameters()


def solve_times():
    print("1. one step's linear solve, 24°: banded + bordering against dense LU")
    rng = np.random.default_rng(0)
    for H in (10.0, 20.0, 40.0):
        for n in (12, 16, 24, 32):
            elements = element_layout(H, decay_length(24.0, PAPER), n)
            system = spectral._CollocationSystem(24.0, H, PAPER, elements)
            m, solver = system.m, system.solver
            args = (rng.uniform(-0.1, 0.1, m), rng.uniform(-1, 1, m),
                    rng.uniform(0, 1, m) * system.norm_weights / H, -1.0,
                    rng.standard_normal(2 * m + 1))
            banded = min(timeit.repeat(lambda: solver._bordered(*args), number=100,
                                       repeat=5)) / 100
            dense = min(timeit.repeat(lambda: solver._dense(*args), number=100,
                                      repeat=5)) / 100
            print(f"   H = {H:4g}, degree {n:2d}, {len(elements)} elements, {2 * m + 1:4d} "
                  f"unknowns: banded {1e6 * banded:6.0f} µs, dense {1e6 * dense:6.0f} µs, "
                  f"ratio {dense / banded:5.2f}")


def newton_steps():
    print("2. Newton steps (step, and step / previous step² within a level; | between "
          "levels)")
    original = spectral._CollocationSystem.relative_step
    steps = []

    def recording(self, x, dx):
        value = original(self, x, dx)
        steps.append((self.m, value))
        return value
    spectral._CollocationSystem.relative_step = recording
    try:
        for rtol in (1e-3, 1e-10):
            for H in (5.0, 10.0, 20.0, 40.0):
                steps.clear()
                controlled_profile(24.0, H, PAPER, rtol, control=SCALARS)
                text, previous = "", None
                for m, s in steps:
                    if previous is not None and previous[0] == m:
                        text += f", {s:.1e} ({s / previous[1] ** 2:.2g})"
                    else:
                        text += f"{' | ' if text else ''}{s:.1e}"
                    previous = (m, s)
                print(f"   rtol {rtol:g}, H = {H:g}: {text}")
    finally:
        spectral._CollocationSystem.relative_step = original


def thick_layers():
    print("3. thick layers near Φ, rtol 1e-8, spectral only: CPU time")
    for ratio in (20.0, 1e3):
        H = ratio * hstop_exact(18.0, PAPER)
        times = {}
        for label, limit in (("banded", spectral_linear.BANDED_MIN_ELEMENTS),
                             ("dense", 10 ** 9)):
            spectral_linear.BANDED_MIN_ELEMENTS = limit
            try:
                t0 = time.process_time()
                ctl = controlled_profile(18.0, H, PAPER, 1e-8, method="spectral")
                times[label] = time.process_time() - t0
            finally:
                spectral_linear.BANDED_MIN_ELEMENTS = 3
        print(f"   18°, {ratio:g} H_stop: total degree {ctl.solved[-1]}, {ctl.profile.status}; "
              f"banded {times['banded']:.2f} s, dense {times['dense']:.2f} s")


def cancellation():
    import error_control as ec

    print("4. bordering cancellation over the error_control layers (rtol 1e-6)")
    ratios, fallbacks, current = {}, [0], [None]
    original = spectral_linear.BorderedSolver._bordered

    def measuring(self, psi_diagonal, b_column, norm_row, corner, rhs):
        m = self.m
        band = self._band.copy()
        band[self._diagonal] += psi_diagonal
        columns = np.zeros((2 * m, 2))
        columns[:, 0], columns[m:, 1] = rhs[:-1], b_column
        try:
            solved = self._banded(band, columns)
            from_f, from_c = solved[:, 0], solved[:, 1]
            d_b = (rhs[-1] - norm_row @ from_f[:m]) / (corner - norm_row @ from_c[:m])
            d = from_f - from_c * d_b
            q = float(np.max(np.abs(from_c * d_b)) / np.max(np.abs(d)))
        except (spectral_linear.SingularSystem, ZeroDivisionError):
            q = math.inf
        ratios.setdefault(current[0], []).append(q)
        step = original(self, psi_diagonal, b_column, norm_row, corner, rhs)
        fallbacks[0] += step is None
        return step
    spectral_linear.BorderedSolver._bordered = measuring
    try:
        with np.errstate(all="ignore"):
            for params in ec.SETS.values():
                for theta in ec.THETAS:
                    hstop = hstop_exact(theta, params)
                    if not math.isfinite(hstop):
                        continue
                    for r in ec.RATIOS:
                        current[0] = r
                        controlled_profile(theta, r * hstop, params, 1e-6)
    finally:
        spectral_linear.BorderedSolver._bordered = original
    for r in sorted(ratios):
        q = np.array(ratios[r])
        print(f"   H/H_stop = {r:<10.8g} bordered steps {q.size:5d}, median {np.median(q):8.2g}, "
              f"max {q.max():8.2g}, above {spectral_linear.MAX_CANCELLATION:g}: "
              f"{int(np.sum(q > spectral_linear.MAX_CANCELLATION))}")
    print(f"   levels that fell back on the dense LU: {fallbacks[0]}")


def main():
    solve_times()
    newton_steps()
    thick_layers()
    if "--cancellation" in sys.argv[1:]:
        cancellation()


if __name__ == "__main__":
    main()
