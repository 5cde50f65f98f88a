"""What several statements of the paper study share: the citation, the steady solve that
stops the study when it fails, and a compact range of numbers for titles."""

from __future__ import annotations

from stzgran.errors import SolverError
from stzgran.solvers.steady import steady_profile
from stzgran.status import Status

#: The paper's citation, used in every claim's source.
PAPER = "Lemaître, PRL 89, 064303 (2002)"


def span(values, digits: int = 7) -> str:
    """One number if the values agree to ``digits`` decimals, else "min–max"."""
    lo, hi = f"{min(values):.{digits}f}", f"{max(values):.{digits}f}"
    return lo if lo == hi else f"{lo}–{hi}"


def solve_steady(theta, H, params, N, label, max_iter):
    """One nonlocal steady profile; a solver failure stops the study (SolverError).

    Parameters
    ----------
    theta, H : float
        Angle (degrees) and height (length).
    params : STZParameters
    N : int
        Mesh intervals.
    label : str
        The statement solving, named in the error.
    max_iter : int
        Newton iteration cap.
    """
    prof = steady_profile(theta, H, params, N=N, model="nonlocal", max_iter=max_iter)
    if prof.status != Status.CONVERGED:
        raise SolverError(f"{label}: steady solve at θ = {theta:g}°, H = {H:g} did not "
                          f"give a flowing state: {prof.message}", status=prof.status,
                          iterations=prof.iterations, residual=prof.residual)
    return prof
