"""Results of the steady solvers: the amplitude problem's solution and a steady profile.

Both are immutable; a solver that refines one builds a new one with
:func:`dataclasses.replace`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from stzgran.discretisation.mesh import Mesh
from stzgran.model.stz import DepthProfile
from stzgran.status import Status

#: Profile statuses whose fields can be used as they stand: a flowing state that met its
#: tolerance, or a layer jammed by the exact criterion (its zero fields are exact).
_USABLE = (Status.CONVERGED, Status.JAMMED)


@dataclass(frozen=True)
class AmplitudeResult:
    """Solution of the amplitude-scaled steady problem (2) at one height.

    Attributes
    ----------
    theta_deg, H : float
        Angle (degrees) and layer height.
    b : float
        b = a^{2/3}, a = mean strain rate = u(H)/(2H). Positive on the flowing branch,
        it crosses zero with a simple root at the discrete H_stop and is negative
        (continuation only, not a physical state) below it.
    mesh : Mesh
        The nodes, shape (N + 1,).
    phi : ndarray, shape (N + 1,)
        Shape of the strain rate, φ = ε̇ / a (unit trapezoid mean).
    psi : ndarray, shape (N + 1,)
        ψ = ω / a = ζ K_ℓ[φ].
    status : Status or str
        :attr:`Status.CONVERGED` or a failure: :attr:`Status.MAX_ITERATIONS`,
        ``"line-search-failed"``, ``"singular-jacobian"``, ``"diverged"`` (see
        :mod:`stzgran.solvers.steady.system`).
    iterations : int
        Newton iterations performed.
    residual : float
        Max-norm of the scaled residual of (E1–E4) at the returned point.
    message : str
        One line on what happened.
    """

    theta_deg: float
    H: float
    b: float
    mesh: Mesh
    phi: np.ndarray
    psi: np.ndarray
    status: str
    iterations: int
    residual: float
    message: str

    @property
    def N(self) -> int:
        return self.mesh.N

    @property
    def ok(self) -> bool:
        """Newton met its tolerance (``b`` and the shape are a solution)."""
        return self.status == Status.CONVERGED

    @property
    def flows(self) -> bool:
        """Converged with b > 0 (the discrete problem has a flowing state)."""
        return self.ok and self.b > 0.0


@dataclass(frozen=True)
class SteadyProfile(DepthProfile):
    """A steady profile of an inclined layer: the depth fields of
    :class:`~stzgran.model.stz.DepthProfile` (Δ = ε̇/(γω); ω = ζ ε̇ in the local model),
    and how they were computed.

    Attributes
    ----------
    status : Status, Verdict or str
        :attr:`Status.CONVERGED` (flowing steady state found), :attr:`Status.JAMMED`
        (H ≤ H_stop by the exact criterion: no flowing steady state; the word
        ``"jammed"`` the profile outputs print), or a failure status.
    iterations : int
        Solver iterations (0 for closed forms).
    residual : float
        Final scaled residual (0 for closed forms).
    message : str
        One line on what happened.
    method : str
        ``"nonlocal"``, ``"local"`` (closed form) or a baseline's name.
    N : int
        Number of mesh intervals.
    mesh_kind : str
        Kind of mesh.
    b : float
        Amplitude variable b = (u(H)/2H)^{2/3} (NaN for the closed form and baselines).
    hstop : float
        The exact H_stop(θ) used for the jammed decision.
    local_deviation : float
        Estimated deviation of the local closed form from the nonlocal profile
        (:func:`~stzgran.solvers.steady.local_model.local_deviation_estimate`); NaN if
        not computed.
    extra : dict
        Further per-profile numbers (``local_deviation_measured``); treat as read-only.
    """

    status: str
    iterations: int
    residual: float
    message: str
    method: str
    N: int
    mesh_kind: str
    b: float = math.nan
    hstop: float = math.nan
    local_deviation: float = math.nan
    extra: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """The profile can be used: a converged flowing state or an exactly jammed layer."""
        return self.status in _USABLE

    @property
    def flows(self) -> bool:
        """A converged flowing steady state."""
        return self.status == Status.CONVERGED

    def summary(self) -> dict:
        """Per-profile metadata for sidecars (scalars only)."""
        return {
            "theta_deg": self.theta_deg, "H": self.H, "status": self.status,
            "model": self.method, "iterations": self.iterations, "residual": self.residual,
            "N": self.N, "mesh": self.mesh_kind, "b": self.b, "hstop": self.hstop,
            "local_deviation_estimate": self.local_deviation,
            "local_deviation_measured": self.extra.get("local_deviation_measured", math.nan),
            "message": self.message,
            "u_surface": float(self.u[-1]), "T_base": float(self.T[0]),
            "Delta_base": float(self.Delta[0]),
        }
