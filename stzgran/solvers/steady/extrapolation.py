"""Richardson extrapolation across nested levels, and its a-posteriori error estimate.

The levels are steady profiles on nested composite meshes of N_k = N_0 2^k intervals
(:mod:`stzgran.solvers.steady.adaptive` solves them); level k's nodes are every other node
of level k + 1, so nodal values are extrapolated node by node.

Candidates and estimate
-----------------------
Each candidate is a set of exponents (:data:`CANDIDATES`); on a window of consecutive
levels it eliminates them (Richardson's linear combination), giving a sequence Y_k of
extrapolated values, one per window ending at level k. The estimate of Y_k is

    E = SAFETY · max(|Y_k − Y_{k−1}|, |Y_{k−1} − Y_{k−2}| / MAX_RATE) / |Y_k|   (+ floor),

which bounds the error of Y_{k−1} when the sequence converges (MAX_RATE = 16 stops a
stall of the sequence from passing for convergence); Y_k is reported. The floor adds
ROUNDING_FLOOR and 1.5 · 1e-14/(G κ1(H) − 1), the rounding of the gain defect that every
level shares (it dominates within ~1e-6 of H_stop; :mod:`stzgran.solvers.steady.adaptive`
forms it). A quantity's sequence counts as converging when |Y_k − Y_{k−1}| ≤ |Y_{k−1} − Y_{k−2}| /
CONVERGING (one level more); a quantity that is not is charged SAFETY times the sum of
both differences, a candidate with no converging quantity is dropped, and the one with the
smallest estimate over all reported quantities (u(H), T(0), Δ(0), max-norm of each profile) is
chosen, one for all, so that the profiles and the scalars agree. Its estimate is raised
to SAFETY times its distance from the runner-up candidate's value where that is larger
(two error models that disagree by δ cannot both be closer than δ/2). When no candidate
qualifies, the finest plain level is reported with SAFETY times the larger of its last two
level differences.
"""

from __future__ import annotations

import numpy as np

from stzgran.solvers.steady.results import SteadyProfile

#: Safety factor on the difference of successive extrapolations. 3 covers a sequence that
#: converges by a factor ≥ 4/3 per level (the slowest rate a candidate may show); with 3,
#: benchmarks/error_control.py measured actual/estimate up to 0.85 (near H_stop, 18°), so
#: 5 keeps a margin of about 2 on every case measured.
SAFETY = 5.0
#: A candidate's successive differences must shrink by at least this factor.
CONVERGING = 4.0 / 3.0
#: Exponent sets eliminated by the candidates (see the module docstring; the error
#: expansions they model are those of :mod:`stzgran.solvers.steady.adaptive`).
CANDIDATES = ((2.0,), (2.0, 4.0), (2.0, 3.0), (2.0, 3.0, 4.0), (4.0 / 3.0, 2.0),
              (4.0 / 3.0, 2.0, 8.0 / 3.0))
#: Largest rate (per doubling) at which a candidate's differences are taken to shrink.
MAX_RATE = 16.0
#: Relative rounding floor added to every estimate (the levels' Newton residuals are
#: ≤ 1e-12 and the extrapolation weights sum to ≤ ~10 in magnitude).
ROUNDING_FLOOR = 1e-13
#: Names of the scalar observables, in the order of ``rel_error_estimate``.
SCALARS = ("u_surface", "T_base", "Delta_base")
#: Every estimate, in the order of the estimate arrays.
CONTROLLED = (*SCALARS, "profiles")
#: The profiles' fields: extrapolated node by node here, compared on the output mesh by
#: the spectral estimate (:mod:`stzgran.solvers.steady.spectral_control`).
FIELDS = ("Delta", "T", "strain_rate", "omega", "u")


def _scalars(prof: SteadyProfile) -> np.ndarray:
    return np.array([prof.u[-1], prof.T[0], prof.Delta[0]])


def _weights(exponents):
    """c with Σ c_j = 1 and Σ c_j 2^(−j e) = 0 for each exponent e (levels j = 0 … m)."""
    m = len(exponents)
    j = np.arange(m + 1)
    A = np.vstack([np.ones(m + 1)] + [2.0 ** (-j * e) for e in exponents])
    rhs = np.zeros(m + 1)
    rhs[0] = 1.0
    return np.linalg.solve(A, rhs)


def _quantities(profs, first, last):
    """Per level first … last: (scalars, fields on level ``first``'s nodes)."""
    out = []
    for k in range(first, last + 1):
        p = profs[k]
        stride = 2 ** (k - first)
        out.append((_scalars(p), {name: getattr(p, name)[::stride] for name in FIELDS}))
    return out


def _extrapolate(profs, exponents, last):
    """Y for the window of len(exponents) + 1 levels ending at ``last`` (on its first nodes)."""
    c = _weights(exponents)
    first = last - len(exponents)
    q = _quantities(profs, first, last)
    scalars = sum(cj * sj for cj, (sj, _) in zip(c, q))
    fields = {name: sum(cj * fj[name] for cj, (_, fj) in zip(c, q)) for name in FIELDS}
    return scalars, fields


def _differences(a, b):
    """Relative differences of two extrapolations (scalars, and max-norm per profile).

    ``b`` is the finer one; its fields live on twice as many nodes as ``a``'s.
    """
    return _differences_strided(a, b, 2)


def _plain(profs):
    """The finest level and SAFETY × the larger of its last two level differences."""
    K = len(profs) - 1
    q = [(_scalars(profs[k]), {n: getattr(profs[k], n) for n in FIELDS}) for k in (K - 2, K - 1, K)]
    d1 = _differences(q[0], q[1]) if K >= 2 else np.full(4, np.inf)
    d2 = _differences(q[1], q[2]) if K >= 1 else np.full(4, np.inf)
    return q[2], SAFETY * np.maximum(d1, d2) + ROUNDING_FLOOR, [profs[K].N]


def _best(profs, chosen=slice(None), floor=ROUNDING_FLOOR):
    """(value, estimate array, window N list, scheme name) of the best qualifying candidate
    (best: the smallest largest estimate among the indices ``chosen``)."""
    K = len(profs) - 1
    found = []
    for exps in CANDIDATES:
        m = len(exps)
        if K < m + 2:
            continue
        y = [_extrapolate(profs, exps, k) for k in (K - 2, K - 1, K)]
        older, newer = _differences(y[0], y[1]), _differences(y[1], y[2])
        converging = (newer <= older / CONVERGING) | (newer <= ROUNDING_FLOOR)
        if not np.any(converging):
            continue
        # A quantity whose differences did not shrink is charged both of them; one whose
        # difference fell faster than MAX_RATE (a stall of the sequence, not convergence:
        # measured at 2 H_stop, 20°, γ = 5, μ = 2, ℓ = 2, a drop of 250× with the error
        # 7× the new difference) is charged older / MAX_RATE.
        spread = np.where(converging, np.maximum(newer, older / MAX_RATE), older + newer)
        est = SAFETY * spread + floor
        name = ", ".join(f"N^-{e:.3g}" for e in exps)
        found.append((float(np.max(est[chosen])), y[2], est, [profs[k].N for k in range(K - m, K + 1)],
                      name, m))
    if not found:
        value, est, window = _plain(profs)
        return value, est + floor, window, "plain"
    found.sort(key=lambda f: f[0])
    _, value, est, window, name, m = found[0]
    if len(found) > 1:
        # Two models of the error that disagree by δ cannot both be within δ/2: the
        # runner-up's distance bounds the chosen value's error from below, so the
        # estimate is at least SAFETY times it (guards against a lucky small difference).
        other = found[1]
        coarse, fine = (other[1], value) if other[5] > m else (value, other[1])
        stride = 2 ** abs(other[5] - m)
        gap = _differences_strided(coarse, fine, stride)
        est = np.maximum(est, SAFETY * gap + floor)
    return value, est, window, name


def _differences_strided(a, b, stride):
    """As :func:`_differences`, ``b``'s fields on ``stride`` times as many nodes as ``a``'s."""
    sa, fa = a
    sb, fb = b
    diff = list(np.abs(sb - sa) / np.abs(sb))
    worst = 0.0
    for name in FIELDS:
        scale = float(np.max(np.abs(fb[name])))
        if scale > 0:
            worst = max(worst, float(np.max(np.abs(fb[name][::stride] - fa[name]))) / scale)
    return np.array(diff + [worst])
