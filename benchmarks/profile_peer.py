"""The obvious peer of ``stzgran profile``: scipy ``solve_bvp`` on the kernel's ODE form.

A competent user without stzgran would write the steady nonlocal problem as the boundary
value problem of the exponential kernel,

    ω − ℓ² ω'' = ζ ε̇(ω),   ω'(0) = ω(0)/ℓ,   ω'(H) = −ω(H)/ℓ,   u' = 2 ε̇,   u(0) = 0,

with ε̇(ω) the positive root of the local rate equation ε̇^{2/3} = g(y)(s − c ε̇/(γω)),
g = E0 (σ/α)^{1/3}, σ = (H − y) sin θ; state [ω, ω', u], an analytic Jacobian, the local
closed form as the start, and the substitution y = H(1 − t²), which makes the
√(H − y) surface behaviour smooth in t (t = 0 at the surface, 1 at the base).

The peer is :func:`stzgran.solvers.peer.peer_profile`; run as a script, this file times it against
``stzgran``'s error-controlled solver at θ = 24°, H = 5 … 40, for accuracies 1e-4 … 1e-10
measured against the independent reference (``stzgran.solvers.reference``), printing the
work-precision table and the time ratios.

Run from the repository root: ``python benchmarks/profile_peer.py [--quick]``.
"""

import math
import os
import sys
from pathlib import Path

# Single-threaded BLAS for both solvers, so that timings compare algorithms (set before
# numpy loads; a user's environment may override it).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from stzgran.status import Status  # noqa: E402
from stzgran.parameters import STZParameters  # noqa: E402

from stzgran.solvers.peer import peer_profile  # noqa: E402


# ------------------------------------------------------------------ the benchmark

THETA = 24.0
HEIGHTS = (5.0, 10.0, 20.0, 40.0)
ACCURACIES = (1e-4, 1e-6, 1e-8, 1e-10)
#: Tolerances tried for both solvers, loosest first; at each accuracy the loosest setting
#: whose achieved error is ≤ the accuracy is timed (the standard work-precision reading,
#: the same for both).
TOLS = tuple(10.0 ** -k for k in range(3, 13))
#: Timing: best CPU time of this many runs (the machine is shared; CPU time of this
#: process is far less noisy than wall time there, and both solvers are single-threaded).
#: With 3, one setting timed twice in a run read 1.85 and 3.03 ms; 7 costs ~1 min.
REPEATS = 7


def _best_time(fn, repeats=REPEATS):
    import time

    best, out = math.inf, None
    for _ in range(repeats):
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return best, out


def _error(values, exact):
    return float(np.max(np.abs(np.asarray(values) / exact - 1)))


def work_precision(theta=THETA, heights=HEIGHTS, accuracies=ACCURACIES, params=None,
                   repeats=REPEATS):
    """Rows {H, accuracy, stzgran_*, peer_*, ratio} of the work-precision comparison.

    For each solver and H, each tolerance of TOLS is run once to find its achieved error
    (worst of u(H), T(0), Δ(0) against stzgran.solvers.reference); at each accuracy the loosest
    tolerance reaching it is then timed. stzgran runs ``controlled_profile`` controlling
    the three scalars (what the peer's accuracy is measured on); its rtol = accuracy run
    is reported too (``asked_*``), as a user who sets --rtol to the accuracy gets it.
    """
    from stzgran.solvers.steady import SCALARS, controlled_profile
    from stzgran.solvers.reference import reference_profile

    params = STZParameters() if params is None else params

    def stz(H, tol):
        ctl = controlled_profile(theta, H, params, tol, control=SCALARS)
        p = ctl.profile
        return (p.u[-1], p.T[0], p.Delta[0]), ctl

    def peer(H, tol):
        r = peer_profile(theta, H, params, tol)
        return (r["u_surface"], r["T_base"], r["Delta_base"]), r

    # Each (solver, H, tolerance) is timed once and reused wherever it recurs (the same
    # setting often reaches several accuracies), so that one setting has one time in the
    # table.
    timed = {}

    def best(name, solve, H, tol):
        if (name, H, tol) not in timed:
            timed[name, H, tol] = _best_time(lambda: solve(H, tol), repeats)
        return timed[name, H, tol]

    rows = []
    for H in heights:
        ref = reference_profile(theta, H, params)
        exact = np.array([ref.u_surface, ref.T_base, ref.Delta_base])
        ladders = {}
        for name, solve in (("stzgran", stz), ("peer", peer)):
            ladder = []
            for tol in TOLS:
                values, info = solve(H, tol)
                ok = info.profile.status == Status.CONVERGED if name == "stzgran" else \
                    info["status"] == 0
                ladder.append((tol, _error(values, exact) if ok else math.inf, info))
            ladders[name] = ladder
        for acc in accuracies:
            row = {"H": H, "accuracy": acc}
            for name, solve in (("stzgran", stz), ("peer", peer)):
                pick = next(((t, e, i) for t, e, i in ladders[name] if e <= acc), None)
                if pick is None:
                    row.update({f"{name}_s": math.nan, f"{name}_error": math.nan,
                                f"{name}_tol": None, f"{name}_size": ""})
                    continue
                tol, err, info = pick
                seconds, _ = best(name, solve, H, tol)
                size = "/".join(str(n) for n in info.solved) if name == "stzgran" else \
                    str(info["nodes"])
                row.update({f"{name}_s": seconds, f"{name}_error": err, f"{name}_tol": tol,
                            f"{name}_size": size})
            asked_s, (values, _) = best("stzgran", stz, H, acc)
            row.update({"asked_s": asked_s, "asked_error": _error(values, exact),
                        "ratio": row["peer_s"] / row["stzgran_s"],
                        "ratio_asked": row["peer_s"] / asked_s})
            rows.append(row)
    return rows


def main():
    quick = "--quick" in sys.argv[1:]
    heights = (5.0, 40.0) if quick else HEIGHTS
    rows = work_precision(heights=heights, repeats=1 if quick else REPEATS)
    print(f"theta = {THETA:g} deg, paper parameters; error: worst of u(H), T(0), Delta(0) "
          "against stzgran.solvers.reference; time: best CPU time of "
          f"{1 if quick else REPEATS} runs, single-threaded BLAS")
    print(f"{'H':>4s} {'accuracy':>8s} | {'stzgran ms':>10s} {'error':>8s} {'rtol':>6s} "
          f"{'levels':>26s} | {'peer ms':>8s} {'error':>8s} {'tol':>6s} {'nodes':>5s} | "
          f"{'ratio':>6s} | {'rtol=acc ms':>11s} {'error':>8s} {'ratio':>6s}")
    for r in rows:
        def tol(t):
            return f"{t:.0e}" if t else "none"
        print(f"{r['H']:4g} {r['accuracy']:8.0e} | {1e3 * r['stzgran_s']:10.2f} "
              f"{r['stzgran_error']:8.1e} {tol(r['stzgran_tol']):>6s} {r['stzgran_size']:>26s} | "
              f"{1e3 * r['peer_s']:8.2f} {r['peer_error']:8.1e} {tol(r['peer_tol']):>6s} "
              f"{r['peer_size']:>5s} | {r['ratio']:6.2f} | {1e3 * r['asked_s']:11.2f} "
              f"{r['asked_error']:8.1e} {r['ratio_asked']:6.2f}")
    print("\npeer time / stzgran time at each accuracy, min … max over H (goal: > 1 at every "
          "accuracy, ≥ 3 at 1e-6 and 1e-10)")
    for acc in ACCURACIES:
        rs = np.array([r["ratio"] for r in rows if r["accuracy"] == acc])
        ra = np.array([r["ratio_asked"] for r in rows if r["accuracy"] == acc])
        print(f"  {acc:7.0e}: best settings {np.nanmin(rs):6.2f} … {np.nanmax(rs):6.2f};"
              f"  stzgran at rtol = accuracy {np.nanmin(ra):6.2f} … {np.nanmax(ra):6.2f}")


if __name__ == "__main__":
    main()
