"""The spectral Newton's steps and solves: what the docs quote about them.

Prints, for the spectral collocation of ``stzgran.solvers.steady``:

1. the time of one Newton step (sparse LU by ``scipy.sparse.linalg.splu``)
   for the layouts of θ = 24°, H = 10, 20, 40 at degrees 12 … 32 per element (best of
   5 × 20 calls, single-threaded BLAS);
2. the Newton steps (relative max-norm) of every level at rtol 1e-3 (the peer benchmark's
   cheapest setting) and 1e-10, H = 5 … 40, and each step over the previous one squared
   (the first level starts from the closed-form guess, later ones interpolated);
3. whole solves of the thick layers near Φ (18°, 20 and 10³ H_stop, rtol 1e-8): CPU time.

Run from the repository root: ``python benchmarks/spectral_solves.py``.
"""

import os
import sys
import time
import timeit
from pathlib import Path

# Single-threaded BLAS, so that the timings compare algorithms (set before numpy loads).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
from stzgran.model import hstop_exact
from stzgran.parameters import STZParameters  # noqa: E402
from stzgran.solvers.mesh import element_layout  # noqa: E402
from stzgran.solvers.steady import (  # noqa: E402
    SCALARS, CollocationSystem, controlled_profile, decay_length, spectral_guess,
)

PAPER = STZParameters()


def solve_times():
    print("1. one Newton step (sparse LU), 24°")
    for H in (10.0, 20.0, 40.0):
        for n in (12, 16, 24, 32):
            elements = element_layout(H, decay_length(24.0, PAPER), n)
            system = CollocationSystem(24.0, H, PAPER, elements)
            level = CollocationSystem(24.0, H, PAPER, elements).solve(
                spectral_guess(24.0, H, PAPER)[0], max_iter=1)
            x = np.concatenate((level.psi, level.chi, level.w, [level.b]))
            F = system.residual(x)
            step = min(timeit.repeat(lambda: system.newton_step(x, F), number=20,
                                     repeat=5)) / 20
            print(f"   H = {H:4g}, degree {n:2d}, {len(elements)} elements, {2 * system.m + 1:4d} "
                  f"unknowns: {1e6 * step:7.0f} µs")


def newton_steps():
    print("2. Newton steps (step, and step / previous step² within a level; | between "
          "levels)")
    original = CollocationSystem.relative_step
    steps = []

    def recording(self, x, dx):
        value = original(self, x, dx)
        steps.append((self.m, value))
        return value
    CollocationSystem.relative_step = recording
    try:
        for rtol in (1e-3, 1e-10):
            for H in (5.0, 10.0, 20.0, 40.0):
                steps.clear()
                controlled_profile(24.0, H, PAPER, rtol)
                text, previous = "", None
                for m, s in steps:
                    if previous is not None and previous[0] == m:
                        text += f", {s:.1e} ({s / previous[1] ** 2:.2g})"
                    else:
                        text += f"{' | ' if text else ''}{s:.1e}"
                    previous = (m, s)
                print(f"   rtol {rtol:g}, H = {H:g}: {text}")
    finally:
        CollocationSystem.relative_step = original


def thick_layers():
    print("3. thick layers near Φ, rtol 1e-8, spectral only: CPU time")
    for ratio in (20.0, 1e3):
        H = ratio * hstop_exact(18.0, PAPER)
        t0 = time.process_time()
        ctl = controlled_profile(18.0, H, PAPER, 1e-8, method="spectral")
        print(f"   18°, {ratio:g} H_stop: total degree {ctl.solved[-1]}, {ctl.status}, "
              f"{time.process_time() - t0:.2f} s")


def main():
    solve_times()
    newton_steps()
    thick_layers()


if __name__ == "__main__":
    main()
