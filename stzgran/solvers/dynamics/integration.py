"""Time integration of the layer equations (:func:`evolve`), the size and horizon limits of
``stzgran evolve``, and the observables the arrest verdict reads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from stzgran.errors import InputError, SolverError
from stzgran.discretisation.mesh import MIN_INTERVALS
from stzgran.status import Status
from stzgran.solvers.dynamics.system import _CHI, _NV, _PHI, LayerDynamics

#: Relative tolerance of the integrator.
DEFAULT_RTOL = 1e-7
#: Absolute tolerance as a fraction of each unknown's scale: small, because a jamming
#: layer's χ, φ and ω decay algebraically and the verdict reads their decay laws.
DEFAULT_ATOL_REL = 1e-14
#: A sample is resolved while χ and √T at the node of largest strain rate exceed this many
#: absolute tolerances (measured: q then agrees to 1e-3 between atol_rel = 1e-12 and
#: 1e-15; it is left out of the verdict otherwise).
RESOLUTION_FACTOR = 100.0


@dataclass(frozen=True)
class EvolveResult:
    """Time integration of the layer, from 0 to ``t_end``.

    Attributes
    ----------
    t : ndarray, shape (k,)
        Snapshot times (0 first, then log-spaced).
    states : list of LayerState
        The fields at each snapshot.
    t_samples : ndarray, shape (m,)
        Log-spaced times at which the verdict's observables are sampled.
    surface_velocity : ndarray, shape (m,)
        u(H, t) at ``t_samples``.
    log_slope : ndarray, shape (m,)
        q = d ln u(H)/d ln t at ``t_samples``, from the right-hand side (not differenced).
    state_rate : ndarray, shape (m,)
        t · max_y |∂ε̇/∂t| / max_y |ε̇|: the relative change of the whole strain-rate
        profile per e-fold of time (0 for a steady state).
    max_T : ndarray, shape (m,)
        max_y T at ``t_samples``.
    strain_rate_samples, chi_samples : ndarray, shape (m, N + 1)
        ε̇(y, t) and χ(y, t) = Λ tanh μζ − Δ at ``t_samples`` (for the space-time map).
    resolved : ndarray of bool, shape (m,)
        Whether χ and φ = √T at the node of largest |ε̇| exceed RESOLUTION_FACTOR times
        their absolute tolerances, so that u(H) and q carry relative accuracy.
    status : Status
        ``Status.CONVERGED``: the integrator reached t_end within its tolerances (a run
        that stops early raises instead).
    message : str
    nfev, njev, nlu, nsteps : int
        Solver statistics (right-hand sides, Jacobians, LU factorisations, steps).
    settings : dict
        Method and settings, for the sidecar.
    dyn : LayerDynamics
    """

    t: np.ndarray
    states: list
    t_samples: np.ndarray
    surface_velocity: np.ndarray
    log_slope: np.ndarray
    state_rate: np.ndarray
    max_T: np.ndarray
    strain_rate_samples: np.ndarray
    chi_samples: np.ndarray
    resolved: np.ndarray
    status: Status
    message: str
    nfev: int
    njev: int
    nlu: int
    nsteps: int
    settings: dict = field(default_factory=dict)
    dyn: LayerDynamics = None

    @property
    def ok(self) -> bool:
        """Whether the integration reached t_end (see :attr:`Status.ok`)."""
        return self.status.ok


#: Samples per decade of time for the verdict's observables.
SAMPLES_PER_DECADE = 20
#: The first snapshot after t = 0 is at t_end × this (six decades of log axis).
FIRST_OUTPUT_FRACTION = 1e-6


#: Longest horizon accepted (model time units). Measured (θ = 24°, H = 1.5, default
#: settings): t_end = 1e12 takes 1139 steps in ~1 s, a jamming layer's u(H) having
#: decayed to 1e-31 of its start; at 1e20 u(H) has crossed zero (it is below the absolute
#: tolerance: nothing is left for the verdict to read) and at 1e50 the integration does
#: not finish in 40 s.
MAX_T_END = 1e12
#: Shortest horizon accepted: t_end × FIRST_OUTPUT_FRACTION, the first log-spaced
#: snapshot, must stay a normal double (≥ 2.2e-308) with room for the sampling grid.
MIN_T_END = 1e-290
#: Most snapshots accepted (each is a full profile: 9 columns × (N + 1) rows of the CSV).
MAX_N_OUT = 10_000
#: Most rows (snapshots × nodes) of evolve.csv: 2e6 rows of 9 numbers are ~200 MB.
MAX_SNAPSHOT_ROWS = 2_000_000
#: Most mesh intervals accepted: 8 × the largest N measured in
#: benchmarks/evolve_speed.py (2048), whose cost per step is linear in N; the integrator's
#: history and Jacobian then take a few hundred MB, N = 1e8 would need tens of GB.
MAX_N = 16_384


def _check_horizon(t_end, n_out):
    if not (isinstance(t_end, (int, float)) and math.isfinite(t_end) and t_end > 0):
        raise InputError(f"--t-end must be finite and positive, got {t_end!r}")
    if t_end < MIN_T_END:
        raise InputError(f"--t-end {t_end:g} is below the shortest horizon, {MIN_T_END:g}: "
                         f"the first snapshot, at t_end × {FIRST_OUTPUT_FRACTION:g}, would leave double "
                         f"precision's normal range; use --t-end ≥ {MIN_T_END:g}")
    if t_end > MAX_T_END:
        raise InputError(f"--t-end {t_end:g} is beyond the longest horizon, {MAX_T_END:g}: "
                         "past it a jamming layer's velocity is below the integrator's "
                         "tolerance and the run only costs time; use --t-end ≤ "
                         f"{MAX_T_END:g}")
    if int(n_out) != n_out or n_out < 2:
        raise InputError(f"--n-out must be an integer ≥ 2 (t = 0 and t_end), got {n_out!r}")
    if n_out > MAX_N_OUT:
        raise InputError(f"--n-out {n_out} is above the most snapshots written, "
                         f"{MAX_N_OUT}; use fewer")


def check_sizes(N, n_out) -> None:
    """Refuse a mesh or a snapshot table too large to hold, before any allocation.

    Parameters
    ----------
    N : int
        Mesh intervals (at most :data:`MAX_N`).
    n_out : int
        Snapshots (at most :data:`MAX_N_OUT`, and n_out × (N + 1) rows at most
        :data:`MAX_SNAPSHOT_ROWS`).
    """
    if int(N) != N or not MIN_INTERVALS <= N <= MAX_N:
        raise InputError(f"--N {N}: grid size N must be an integer ≥ {MIN_INTERVALS} and at "
                         f"most {MAX_N} for the time integrator (its memory grows with N)")
    _check_horizon(1.0, n_out)
    if n_out * (N + 1) > MAX_SNAPSHOT_ROWS:
        raise InputError(f"--n-out {n_out} × (N + 1) = {n_out * (N + 1)} rows of evolve.csv "
                         f"is above {MAX_SNAPSHOT_ROWS}; use fewer snapshots or a coarser "
                         "mesh")


def evolve(dyn: LayerDynamics, z0, t_end, n_out=25, method="BDF", rtol=DEFAULT_RTOL,
           atol_rel=DEFAULT_ATOL_REL) -> EvolveResult:
    """Integrate the layer equations from state z0 over [0, t_end].

    Parameters
    ----------
    dyn : LayerDynamics
    z0 : ndarray, shape (4 (N + 1),)
        Initial state (see :meth:`LayerDynamics.initial_state`).
    t_end : float
        Horizon, in the model's time unit (E0 = α = 1: the collision time at T = 1).
    n_out : int
        Number of snapshots: t = 0 and n_out − 1 log-spaced times from
        t_end × 1e-6 to t_end (just t_end if n_out = 2).
    method : {"BDF", "Radau"}
        Implicit scipy integrator; both take the sparse Jacobian.
    rtol, atol_rel : float
        Relative tolerance; absolute tolerance per unknown as a fraction of its scale.

    Raises
    ------
    SolverError
        If the integrator stops before t_end.
    """
    _check_horizon(t_end, n_out)
    if method not in ("BDF", "Radau"):
        raise InputError(f"unknown method {method!r}; use 'BDF' or 'Radau'")
    t_first = t_end * FIRST_OUTPUT_FRACTION
    later = np.geomspace(t_first, t_end, int(n_out) - 1) if n_out > 2 else np.array([t_end])
    t_out = np.concatenate(([0.0], later))
    decades = math.log10(t_end / t_first)
    t_samples = np.geomspace(t_first, t_end, int(round(SAMPLES_PER_DECADE * decades)) + 1)
    try:
        sol = solve_ivp(dyn.fun, (0.0, float(t_end)), z0, method=method, jac=dyn.jac,
                        rtol=rtol, atol=atol_rel * dyn.scales, dense_output=True)
    except RuntimeError as exc:
        # SuperLU refuses an exactly singular I − cJ (seen for μ tan θ ≈ 16 on 8
        # intervals): the integrator cannot take its Newton step, which is a failure
        # of this run, not a bug.
        if "singular" not in str(exc):
            raise
        raise SolverError(f"time integration failed: the implicit step's matrix I − cJ "
                          f"is exactly singular ({exc}); try a finer --N or a smaller "
                          "--rtol", status=Status.INTEGRATION_FAILED) from exc
    if sol.status != 0:
        raise SolverError(f"time integration stopped at t = {sol.t[-1]:.4g} < t_end = "
                          f"{t_end:g}: {sol.message}", status=Status.INTEGRATION_FAILED,
                          iterations=sol.nfev)
    # Snapshots and samples from BDF's own interpolant (same order as its steps), so
    # that sol.t lists the accepted steps.
    snaps = [dyn.fields(z) for z in sol.sol(t_out).T]
    snaps[0] = dyn.fields(z0)
    Zs = sol.sol(t_samples)
    us, q, rate_rel, maxT = _observables(dyn, t_samples, Zs)
    chi_s = Zs[_CHI::_NV].T.copy()
    phi_s = np.maximum(Zs[_PHI::_NV].T, 0.0)
    rate_s = dyn.strain_rate(chi_s, phi_s)
    peak = np.argmax(np.abs(rate_s), axis=1)
    rows = np.arange(peak.size)
    resolved = ((np.abs(chi_s[rows, peak]) > RESOLUTION_FACTOR * atol_rel * dyn.tanh)
                & (phi_s[rows, peak] > RESOLUTION_FACTOR * atol_rel * dyn.phi_ref))
    settings = dict(method=method, formulation="fast-omega method of lines",
                    N=dyn.mesh.N, mesh=dyn.mesh.kind, grading=dyn.mesh.grading,
                    rtol=rtol, atol_rel=atol_rel, tau_rel=dyn.tau_rel, tau=dyn.tau,
                    phi_reg=dyn.phi_reg, t_end=float(t_end), n_out=int(n_out),
                    samples_per_decade=SAMPLES_PER_DECADE)
    return EvolveResult(t_out, snaps, t_samples, us, q, rate_rel, maxT, rate_s, chi_s,
                        resolved, Status.CONVERGED, sol.message,
                        int(sol.nfev), int(sol.njev), int(sol.nlu), int(sol.t.size - 1),
                        settings, dyn)


def _observables(dyn: LayerDynamics, t, Z):
    """u(H), q = d ln u(H)/d ln t, the relative profile rate and max T at each column of Z."""
    n_t = t.size
    us = np.empty(n_t)
    q = np.empty(n_t)
    rel = np.empty(n_t)
    maxT = np.empty(n_t)
    Ec = dyn.params.E0 * dyn.c
    for k in range(n_t):
        z = Z[:, k]
        dz = dyn.fun(t[k], z)
        chi, _, phi, _ = dyn.unpack(z)
        dchi, _, dphi, _ = dyn.unpack(dz)
        rate = Ec * phi * chi
        drate = Ec * (dphi * chi + phi * dchi)
        us[k] = 2.0 * dyn.weights @ rate
        dus = 2.0 * dyn.weights @ drate
        q[k] = t[k] * dus / us[k] if us[k] != 0 else 0.0
        peak = np.max(np.abs(rate))
        rel[k] = t[k] * np.max(np.abs(drate)) / peak if peak > 0 else 0.0
        maxT[k] = np.max(np.maximum(phi, 0.0)) ** 2
    return us, q, rel, maxT
