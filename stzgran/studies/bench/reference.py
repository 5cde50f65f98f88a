"""What the bench measures against: the exact H_stop, the exact verdict and the
independent profile reference."""

from __future__ import annotations

import math

from stzgran.errors import SolverError
from stzgran.model.stz import gain_defect, hstop_exact, linear_gain
from stzgran.parameters import STZParameters
from stzgran.status import Status, Verdict

#: Working precision (decimal digits) of the mpmath closed form: far beyond double, so
#: the double-precision closed form's own rounding is measurable against it.
REFERENCE_DPS = 40
#: What the mpmath reference is called in the rows.
MPMATH_KIND = "closed form in 40-digit arithmetic (mpmath)"


def hstop_reference(theta_deg: float, params: STZParameters) -> tuple[float, str]:
    """The exact H_stop and what computed it.

    The closed form :func:`~stzgran.model.stz.hstop_exact` evaluated in 40-digit arithmetic
    (mpmath, from the same binary inputs) when mpmath is installed, so that the
    double-precision closed form's own rounding (≤ 1e-14) is measurable too; otherwise
    :func:`~stzgran.model.stz.hstop_exact` itself. Both agree to ≤ 1e-14 relative
    (tests/thresholds/test_exact.py), far below every other method's error.

    Returns
    -------
    (float, str)
        H_stop (units of ℓ's unit; ∞ at θ ≤ Φ) and the name of the reference.
    """
    try:
        import mpmath
    except ImportError:  # pragma: no cover - mpmath ships with sympy, usually present
        return float(hstop_exact(theta_deg, params)), "hstop_exact (double precision)"
    with mpmath.workdps(REFERENCE_DPS):
        z = mpmath.tan(mpmath.mpf(float(theta_deg)) * mpmath.pi / 180)
        A = mpmath.mpf(params.gamma) * z * mpmath.tanh(mpmath.mpf(params.mu) * z)
        if A <= 1:
            return math.inf, MPMATH_KIND
        q = mpmath.sqrt(A - 1)
        value = float(2 * mpmath.mpf(params.ell) * mpmath.atan(1 / q) / q)
    return value, MPMATH_KIND


def gain(theta_deg: float, params: STZParameters) -> float:
    """The zero-amplitude gain A = γ tanθ tanh(μ tanθ) at one angle (flow needs A > 1)."""
    return float(linear_gain(math.tan(math.radians(theta_deg)), params))


def exact_verdict(theta_deg: float, H: float, params: STZParameters) -> tuple[Verdict, float]:
    """sign(A κ1(H) − 1): the exact verdict and its value (κ1 < 1, so θ ≤ Φ jams)."""
    value = gain_defect(theta_deg, H, params)
    return (Verdict.FLOWING if value > 0 else Verdict.JAMMED), value


def profile_reference(theta: float, H: float, params: STZParameters) -> dict:
    """u(H) from the independent reference solver (stzgran.solvers.reference), with its
    estimate; a SolverError if the reference did not converge."""
    from stzgran.solvers.reference import reference_profile

    r = reference_profile(theta, H, params)
    if r.status != Status.CONVERGED:
        raise SolverError(f"profile reference at H = {H:g} did not converge "
                          f"(estimate {r.error_estimate['u_surface']:.1g})", status=r.status)
    return dict(u=r.u_surface, error_estimate=r.error_estimate["u_surface"],
                kind="stzgran.solvers.reference (spectral-element Nyström, 12 digits)")
