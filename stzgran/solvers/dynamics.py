"""Time-dependent STZ equations of the inclined layer (method of lines, ``docs/evolve.md``)
and of the uniform shear cell. Entries: :func:`evolve`, :func:`integrate_shear_cell`."""

import math
import warnings
from collections import namedtuple
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy import sparse
from scipy.integrate import solve_ivp

from stzgran import regression
from stzgran.budget import Timer
from stzgran.solvers.mesh import (KernelOperator, tridiagonal_product, MIN_INTERVALS,
                                  check_height_over_ell, make_mesh)
from stzgran.model import (check_angle, check_rates, hstop_exact, local_profile, shear_stress,
                           strain_rate, stress_ratio)
from stzgran.parameters import STZParameters, check_positive
from stzgran.solvers.steady import steady_profile
from stzgran.status import InputError, Outcome, SolverError, Status, Verdict, shown_against

#: Unknowns per node, interleaved node-major in the state vector.
_NV = 4
_CHI, _LAM, _PHI, _OMG = range(_NV)
DEFAULT_N = 256
#: ω relaxation time as a fraction of the fastest physical time scale.
DEFAULT_TAU_REL = 1e-7
#: φ_c as a fraction of √T_ref (backward-shear regularisation).
DEFAULT_PHI_REG = 1e-8
#: μ tan θ accepted: below, the rates (∝ (μζ)^{2.5}) underflow; above, χ relaxes cosh(μζ)
#: ≳ 1e5 times faster than T and the thin layers' I − cJ can be exactly singular.
MIN_MU_ZETA = 1e-30
MAX_DYNAMIC_MU_ZETA = 12.0
DEFAULT_RTOL = 1e-7
#: Absolute tolerance per unknown as a fraction of its scale (the verdict reads decay laws).
DEFAULT_ATOL_REL = 1e-14
#: A sample is resolved while χ and √T at the peak of ε̇ exceed this many absolute tolerances.
RESOLUTION_FACTOR = 100.0
SAMPLES_PER_DECADE = 20
#: Past MAX_T_END a jamming u(H) is below the tolerance.
MAX_T_END = 1e12
MIN_T_END = 1e-290
MAX_N_OUT = 10_000
#: Most rows of evolve.csv (snapshots × nodes).
MAX_SNAPSHOT_ROWS = 2_000_000
MAX_N = 16_384
DEFAULT_PERTURBATION = 1e-6


class LayerState(namedtuple("LayerState", "y Delta Lambda T strain_rate omega u")):
    """The layer at one time, arrays of shape (N + 1,): heights y, STZ bias Δ, density Λ, T = φ²,
    ε̇ = E0 c √T χ, creation rate ω and the velocity u(y) = ∫_0^y 2 ε̇ dy' (trapezoid rule)."""

    @property
    def surface_velocity(self) -> float:
        """u(H)."""
        return float(self.u[-1])


def check_integrable(theta_deg, params: STZParameters) -> None:
    """InputError unless MIN_MU_ZETA ≤ μ tan θ ≤ MAX_DYNAMIC_MU_ZETA at every angle (degrees)."""
    theta = np.atleast_1d(check_angle(theta_deg))
    mz, low = check_rates(theta, params), params.mu * math.tan(math.radians(theta.min()))
    if low < MIN_MU_ZETA:
        raise InputError(f"μ tan θ = {low:.3g} (θ = {theta.min():g}°) is too small for the time "
                         f"integrator (its rates underflow); use μ tan θ ≥ {MIN_MU_ZETA:g}")
    if mz > MAX_DYNAMIC_MU_ZETA:
        steepest = math.degrees(math.atan(MAX_DYNAMIC_MU_ZETA / params.mu))
        raise InputError(f"μ tan θ = {mz:.3g} (θ = {theta.max():g}°): rates spanning cosh(μ tan "
                         f"θ) = {math.cosh(mz):.2g} are beyond the time integrator; use θ ≤ "
                         f"{steepest:.4g}° here, or the exact, linear or nonlinear method")


class LayerDynamics:
    """Method-of-lines right-hand side of the layer equations and its Jacobian's sparsity.

    Parameters
    ----------
    theta_deg : float — inclination θ (degrees), in (0°, 90°).
    H : float — layer height (units of ℓ), > 0.
    N : int — number of mesh intervals.
    mesh : {"graded", "composite", "uniform"} — mesh kind (:func:`stzgran.solvers.mesh.make_mesh`).
    """

    def __init__(self, theta_deg, H, params: STZParameters, N=DEFAULT_N, mesh="graded"):
        check_integrable(theta_deg, params)
        p = self.params = params
        self.theta_deg = theta_deg = float(theta_deg)
        check_height_over_ell(float(H), params.ell)
        self.mesh = make_mesh(mesh, H, N, ell=params.ell)
        self.H, self.y = self.mesh.H, self.mesh.y
        self.n = self.y.size
        self.kernel = KernelOperator(self.mesh, params.ell)
        self.zeta = math.tan(math.radians(theta_deg))
        mz = p.mu * self.zeta
        self.s, self.c, self.tanh = math.sinh(mz), math.cosh(mz), math.tanh(mz)
        self.sigma = shear_stress(self.y, self.H, theta_deg)
        self.sigma[-1] = 0.0  # exactly 0 at the free surface, whatever the rounding
        self._m_off, self._m_diag, _ = self.kernel.mass
        self.lumped_mass = tridiagonal_product(self._m_off, self._m_diag, np.ones(self.n))
        # χ ≤ tanh μζ, so φ relaxes below φ_ref = √(σ(0) E0 s / α).
        self.phi_ref = math.sqrt(self.sigma[0] * p.E0 * self.s / p.alpha)
        self.omega_ref = self.zeta * p.E0 * self.c * self.phi_ref * self.tanh
        fastest = max(p.alpha * self.phi_ref,
                      (p.gamma * self.omega_ref + p.E0 * self.c * self.phi_ref) / p.eps0)
        self.tau, self.phi_c = DEFAULT_TAU_REL / fastest, DEFAULT_PHI_REG * self.phi_ref
        self.scales = np.tile([self.tanh, 1.0, self.phi_ref, self.omega_ref], self.n)
        self.relaxation_time = max(1.0 / (p.alpha * self.phi_ref),
                                   p.eps0 / (p.E0 * self.c * self.phi_ref),
                                   p.eps0 / (p.gamma * self.omega_ref))
        self.jac_sparsity = sparse.kron(
            sparse.diags([1.0, 1.0, 1.0], [-1, 0, 1], shape=(self.n, self.n)),
            np.ones((_NV, _NV)), format="csc")

    def unpack(self, z):
        """(χ, Λ, φ, ω), views of shape (N + 1,) (or (N + 1, k) for z of shape (4n, k))."""
        return z[_CHI::_NV], z[_LAM::_NV], z[_PHI::_NV], z[_OMG::_NV]

    def strain_rate(self, chi, phi):
        """ε̇ = E0 c φ χ."""
        return self.params.E0 * self.c * phi * chi

    def initial_state(self, Delta, Lambda, T) -> np.ndarray:
        """State vector from Δ, Λ, T (arrays of shape (N + 1,) or scalars), ω = K_ℓ[ω0]."""
        Delta, Lambda, T = (np.broadcast_to(np.asarray(a, float), (self.n,))
                            for a in (Delta, Lambda, T))
        chi = Lambda * self.tanh - Delta
        phi = np.sqrt(T)
        omega = self.kernel.apply(self.zeta * np.abs(self.strain_rate(chi, phi)))
        return np.stack((chi, Lambda, phi, omega), axis=1).ravel()  # node-major

    def fields(self, z) -> LayerState:
        """Physical fields of a state vector z, shape (4 (N + 1),)."""
        chi, Lambda, phi, omega = (np.array(a) for a in self.unpack(z))
        phi = np.maximum(phi, 0.0)
        rate = self.strain_rate(chi, phi)
        u = np.concatenate(([0.0], np.cumsum(np.diff(self.y) * (rate[1:] + rate[:-1]))))
        return LayerState(self.y.copy(), Lambda * self.tanh - chi, Lambda, phi * phi, rate,
                          omega, u)

    def fun(self, t, z):
        """dz/dt, shape (4 (N + 1),)."""
        p = self.params
        chi, Lambda, phi, omega = self.unpack(z)
        rate = self.strain_rate(chi, phi)
        G = np.where(chi < 0, chi * phi / (np.abs(phi) + self.phi_c), chi)  # φ = 0 invariant
        out = np.empty_like(z)
        dchi, dlam, dphi, domg = self.unpack(out)
        dchi[:] = (p.gamma * omega * (self.tanh - chi) - rate) / p.eps0
        dlam[:] = p.gamma * omega * (1.0 - Lambda) / p.eps0
        dphi[:] = 0.5 * (self.sigma * p.E0 * self.c * G - p.alpha * phi * np.abs(phi))
        domg[:] = self.kernel_residual(self.zeta * np.abs(rate), omega) / (
            self.tau * self.lumped_mass)
        return out

    def kernel_residual(self, source, omega):
        """M ω0 − A ω as M (ω0 − ω) − ℓ² S ω − ℓ B ω, S ω from fluxes (round-off ε ℓ/h)."""
        ell = self.params.ell
        flux = np.diff(omega) / self.mesh.h
        stiff = np.zeros_like(omega)
        stiff[:-1] -= flux
        stiff[1:] += flux
        out = tridiagonal_product(self._m_off, self._m_diag, source - omega) - ell * ell * stiff
        out[0] -= ell * omega[0]
        out[-1] -= ell * omega[-1]
        return out


def initial_fields(dyn: LayerDynamics, init: str, *, Lambda0=1.0, H0=None, theta0_deg=None,
                   perturbation=DEFAULT_PERTURBATION, source=None):
    """Δ, Λ, T, shape (N + 1,), of the initial state ``init`` (``stzgran evolve``'s options,
    ``docs/evolve.md``) on the mesh of ``dyn``, and its steady source (``source``: one solved
    already, which a re-run reuses; None unless "steady")."""
    if init == "uniform":   # the mean-field (local) profile Δ = 1/(γζ), T = σ E0 K/α
        prof = local_profile(dyn.theta_deg, dyn.H, dyn.y, dyn.params)
        if not prof.flows:
            raise InputError(f"--init uniform needs a flowing mean-field state, only above the "
                             f"Coulomb angle; θ = {dyn.theta_deg:g}° is not; use --init jammed")
        return prof.Delta, Lambda0, prof.T, None
    if init == "jammed":    # Δ = 0, the farthest from yield, T = perturbation · σ E0 s/α
        check_positive("the T perturbation", perturbation)
        p = dyn.params
        return np.zeros(dyn.n), Lambda0, perturbation * dyn.sigma * p.E0 * dyn.s / p.alpha, None
    if init != "steady":
        raise InputError(f"init {init!r}: use one of steady, uniform, jammed")
    if source is None:
        theta0 = dyn.theta_deg if theta0_deg is None else float(check_angle(theta0_deg))
        hstop0 = float(hstop_exact(theta0, dyn.params))
        if not math.isfinite(hstop0):
            raise InputError(f"--init steady: no layer flows at θ0 = {theta0:g}° (at or below "
                             "the Coulomb angle); give --theta-init above it, or --init jammed")
        H0 = float(2.0 * max(dyn.H, hstop0) if H0 is None else H0)
        check_positive("--H-init", H0)
        if H0 <= hstop0:
            raise InputError(f"--init steady: the source layer H0 = {H0:g} at θ0 = {theta0:g}° "
                             f"is below H_stop = {hstop0:.6g}; give --H-init above it")
        source = steady_profile(theta0, H0, dyn.params)
        if not source.flows:
            raise SolverError(f"steady solver for the initial state: {source.message}",
                              status=source.status, iterations=source.iterations,
                              residual=source.residual)
    x, x0 = dyn.y / dyn.H, np.asarray(source.y, float) / float(source.H)
    scale = float(shear_stress(0.0, dyn.H, dyn.theta_deg)
                  / shear_stress(0.0, float(source.H), float(source.theta_deg)))
    return (np.interp(x, x0, source.Delta), Lambda0,
            np.maximum(np.interp(x, x0, source.T), 0.0) * scale, source)


@dataclass(frozen=True)
class EvolveResult(Outcome):
    """Time integration of the layer from 0 to ``t_end``; samples have shape (m,)."""

    t: np.ndarray                    # snapshot times, shape (k,): 0, then log-spaced
    states: list                     # LayerState at each snapshot
    t_samples: np.ndarray            # log-spaced times of the verdict's observables
    surface_velocity: np.ndarray     # u(H, t)
    log_slope: np.ndarray            # q = d ln u(H)/d ln t
    state_rate: np.ndarray           # t max_y |∂ε̇/∂t| / max_y |ε̇| (0 when steady)
    max_T: np.ndarray                # max_y T
    strain_rate_samples: np.ndarray  # ε̇(y, t), shape (m, N + 1)
    chi_samples: np.ndarray          # χ(y, t), shape (m, N + 1)
    resolved: np.ndarray             # χ, φ at the peak of |ε̇| above RESOLUTION_FACTOR atol
    status: Status                   # CONVERGED (a run that stops early raises)
    message: str                     # the integrator's message
    nfev: int
    njev: int
    nlu: int
    nsteps: int
    settings: dict = field(default_factory=dict)  # method and settings, for the sidecar
    dyn: LayerDynamics = None

    @property
    def scheme(self) -> str:
        """The scheme that ran, in words."""
        s = self.settings
        return (f"fast-ω method of lines on {s['N']} {s['mesh']} intervals, scipy {s['method']} "
                f"(rtol {s['rtol']:g}) with its finite-difference block-tridiagonal Jacobian")

    def __repr__(self) -> str:
        return (f"EvolveResult({self.status}: t = 0 … {self.t[-1]:g} in {self.nsteps} steps, "
                f"u(H) = {self.surface_velocity[-1]:.4g} at the end; {self.scheme})")


def check_sizes(N, n_out, t_end=1.0) -> None:
    """Refuse N intervals, n_out snapshots or ``t_end`` out of range, before any allocation."""
    if not MIN_T_END <= t_end <= MAX_T_END:
        raise InputError(f"--t-end {t_end:g}: use {MIN_T_END:g} ≤ t_end ≤ {MAX_T_END:g}")
    if int(n_out) != n_out or not 2 <= n_out <= MAX_N_OUT:
        raise InputError(f"--n-out must be an integer ≥ 2 (t = 0 and t_end) and ≤ {MAX_N_OUT}, "
                         f"got {n_out!r}")
    if int(N) != N or not MIN_INTERVALS <= N <= MAX_N:
        raise InputError(f"--N {N}: grid size N must be an integer ≥ {MIN_INTERVALS} and at "
                         f"most {MAX_N} for the time integrator (its memory grows with N)")
    if n_out * (N + 1) > MAX_SNAPSHOT_ROWS:
        raise InputError(f"--n-out {n_out} × (N + 1) = {n_out * (N + 1)} rows of evolve.csv "
                         f"is above {MAX_SNAPSHOT_ROWS}; use fewer snapshots or a coarser mesh")


def evolve(dyn: LayerDynamics, z0, t_end, n_out=25, method="BDF",
           rtol=DEFAULT_RTOL) -> EvolveResult:
    """Integrate the layer equations from state z0 over [0, t_end]; SolverError if it stops.

    Parameters
    ----------
    z0 : ndarray, shape (4 (N + 1),) — initial state (:meth:`LayerDynamics.initial_state`).
    t_end : float — horizon (model time: E0 = α = 1).
    n_out : int — snapshots: t = 0 and n_out − 1 log-spaced times from t_end × 1e-6 to t_end.
    method : {"BDF", "Radau"} — implicit scipy integrator.
    rtol : float — its relative tolerance (the absolute one: DEFAULT_ATOL_REL × each scale).
    """
    check_sizes(dyn.mesh.N, n_out, t_end)
    if method not in ("BDF", "Radau"):
        raise InputError(f"unknown method {method!r}; use 'BDF' or 'Radau'")
    t_first = t_end * 1e-6
    later = np.geomspace(t_first, t_end, int(n_out) - 1) if n_out > 2 else np.array([t_end])
    t_out = np.concatenate(([0.0], later))
    t_samples = np.geomspace(t_first, t_end, 6 * SAMPLES_PER_DECADE + 1)  # the six decades
    floors = RESOLUTION_FACTOR * DEFAULT_ATOL_REL * np.array([dyn.tanh, dyn.phi_ref])
    rate_floor = DEEP_DECAY * float(np.max(np.abs(dyn.strain_rate(z0[_CHI::_NV], z0[_PHI::_NV]))))

    def arrested(t, z):     # > 0 until χ or φ is unresolved at every node, ε̇ < DEEP_DECAY × ε̇(0)
        chi, phi = z[_CHI::_NV], z[_PHI::_NV]
        return max(np.max(np.minimum(np.abs(chi) / floors[0], np.abs(phi) / floors[1])),
                   np.max(np.abs(dyn.strain_rate(chi, phi))) / rate_floor) - 1.0

    arrested.terminal, arrested.direction = True, -1
    try:
        sol = solve_ivp(dyn.fun, (0.0, float(t_end)), z0, method=method,
                        jac_sparsity=dyn.jac_sparsity, events=arrested if rate_floor else None,
                        rtol=rtol, atol=DEFAULT_ATOL_REL * dyn.scales, dense_output=True)
    except RuntimeError as exc:
        # SuperLU refuses an exactly singular I − cJ: a failure of this run, not a bug.
        if "singular" not in str(exc):
            raise
        raise SolverError(f"time integration failed: I − cJ is exactly singular ({exc}); "
                          "try a finer --N or a smaller --rtol",
                          status=Status.INTEGRATION_FAILED) from exc
    if sol.status == -1:
        raise SolverError(f"time integration stopped at t = {sol.t[-1]:.4g} < t_end = "
                          f"{t_end:g}: {sol.message}", status=Status.INTEGRATION_FAILED,
                          iterations=sol.nfev)
    t_stop, phi_stop = sol.t[-1], sol.y[_PHI::_NV, -1:]

    def trajectory(t):  # past an arrest, its exact continuation: ε̇ = ω = 0, φ cooling freely
        Z, late = sol.sol(np.minimum(t, t_stop)), t > t_stop
        Z[_CHI::_NV, late], Z[_OMG::_NV, late] = 0.0, 0.0
        Z[_PHI::_NV, late] = phi_stop / (1 + 0.5 * dyn.params.alpha * phi_stop * (t[late] - t_stop))
        return Z

    snaps = [dyn.fields(z0)] + [dyn.fields(z) for z in trajectory(t_out[1:]).T]
    Zs = trajectory(t_samples)
    chi, _, phi, _ = (a.T for a in dyn.unpack(Zs))  # shape (m, N + 1)
    phi = np.maximum(phi, 0.0)
    rate = dyn.strain_rate(chi, phi)
    us = 2.0 * rate @ dyn.mesh.trapezoid_weights()
    peak = np.max(np.abs(rate), axis=1)
    # Rates by differences in ln t, not from the right-hand side: that multiplies the
    # integrator's error in the slaved χ by the stiffness t E0 c φ/ε0 (~1e9 on steep slopes).
    lt = np.log(t_samples)
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.where(us != 0, np.gradient(np.log(np.abs(us)), lt), 0.0)
        rate_rel = np.where(peak > 0, np.max(np.abs(np.gradient(rate, lt, axis=0)), axis=1)
                            / peak, 0.0)
    rows, at = np.arange(t_samples.size), np.argmax(np.abs(rate), axis=1)
    resolved = (np.abs(chi[rows, at]) > floors[0]) & (phi[rows, at] > floors[1])
    settings = dict(method=method, N=dyn.mesh.N, mesh=dyn.mesh.kind, grading=dyn.mesh.grading,
                    rtol=rtol, atol_rel=DEFAULT_ATOL_REL, tau_rel=DEFAULT_TAU_REL, tau=dyn.tau,
                    phi_reg=DEFAULT_PHI_REG, t_end=float(t_end), n_out=int(n_out),
                    samples_per_decade=SAMPLES_PER_DECADE,
                    arrested_at=float(t_stop) if sol.status == 1 else None)
    return EvolveResult(t_out, snaps, t_samples, us, q, rate_rel, np.max(phi, axis=1) ** 2,
                        rate, chi.copy(), resolved, Status.CONVERGED,
                        sol.message + (" (arrested: continued exactly)" if sol.status else ""),
                        int(sol.nfev), int(sol.njev), int(sol.nlu), int(sol.t.size - 1),
                        settings, dyn)


#: The verdict's window (decades; its start in relaxation times) and criteria (docs/evolve.md).
WINDOW_DECADES = 0.5
MIN_WINDOW_START = 100.0
DEEP_WINDOW_START = 1.0
DEEP_DECAY = 1e-8
Q_JAM = -1.5
Q_FLOW = 1e-3
Q_LEVEL = -0.5
RISE_MIN = 0.1
#: Slacks on "q rises monotonically" and "the rates decrease" (the integrator's noise).
TREND_SLACK = 1e-3
SETTLED_SLACK = 1e-4
VERDICT_THRESHOLDS = dict(Q_JAM=Q_JAM, Q_FLOW=Q_FLOW, Q_LEVEL=Q_LEVEL, RISE_MIN=RISE_MIN,
                          WINDOW_DECADES=WINDOW_DECADES, MIN_WINDOW_START=MIN_WINDOW_START,
                          RESOLUTION_FACTOR=RESOLUTION_FACTOR)


#: Verdict of a finite-horizon integration: ``verdict`` (FLOWING, JAMMED or UNDECIDED),
#: ``reason`` (which criterion decided, or why none could) and ``evidence`` (its numbers).
ArrestVerdict = namedtuple("ArrestVerdict", "verdict reason evidence")


def classify_arrest(result: EvolveResult) -> ArrestVerdict:
    """Decide flowing / jammed / undecided over the last resolved half decade (docs/evolve.md)."""
    dyn = result.dyn
    t, u, q, rate = (result.t_samples, result.surface_velocity, result.log_slope,
                     result.state_rate)
    evidence = dict(relaxation_time=dyn.relaxation_time,
                    surface_velocity_start=float(result.states[0].surface_velocity),
                    thresholds=VERDICT_THRESHOLDS)

    def done(verdict, reason):
        return ArrestVerdict(verdict, reason, evidence)

    if result.max_T[-1] == 0.0:
        return done(Verdict.JAMMED, "T = 0 at every depth: the layer has stopped exactly")
    resolved = result.resolved & (u != 0)
    relax, u0 = dyn.relaxation_time, abs(evidence["surface_velocity_start"])
    if not resolved.any():  # steep slopes: χ relaxes cosh(μζ) times faster than T
        evidence.update(decay_from_peak=float(np.max(np.abs(u)) / u0) if u0 else math.inf)
        if evidence["decay_from_peak"] <= DEEP_DECAY:
            return done(Verdict.JAMMED, f"u(H) fell below {DEEP_DECAY:g} of its initial value "
                        "before the first sample, under the integrator's resolution: a deep arrest")
        return done(Verdict.UNDECIDED, "the strain rate is below the integrator's resolution at "
                    "every sample; lower atol_rel")
    last = int(np.nonzero(resolved)[0][-1])
    t_b = float(t[last])
    t_a = t_b * 10.0 ** (-WINDOW_DECADES)
    win = (t >= t_a * (1 - 1e-12)) & (t <= t_b)
    tw, uw, qw, rw = t[win], u[win], q[win], rate[win]
    peak = max(float(np.max(np.abs(u[:last + 1]))), u0)
    depth = float(abs(uw[-1]) / peak) if peak > 0 else 0.0
    evidence.update(
        window=[t_a, t_b], window_in_relaxation_times=[t_a / relax, t_b / relax],
        log_slope_start=float(qw[0]), log_slope_end=float(qw[-1]),
        log_slope_min=float(qw.min()), log_slope_max=float(qw.max()),
        profile_rate_end=float(rw[-1]), profile_rate_max=float(rw.max()),
        surface_velocity_exponent=regression.loglog_slope(tw, uw, magnitude=True),
        max_T_exponent=regression.loglog_slope(tw, result.max_T[win], magnitude=True),
        decay_from_peak=depth)
    steep = bool(np.all(qw <= Q_JAM) and qw[-1] <= qw[0] + RISE_MIN)
    same_sign = bool(np.all(np.sign(uw) == np.sign(uw[0])))
    early = t_a < MIN_WINDOW_START * relax
    cut_short = last < t.size - 1
    deep = depth <= DEEP_DECAY and (cut_short or t_a >= DEEP_WINDOW_START * relax)
    if early and steep and same_sign and deep:
        until = "until below the integrator's resolution at" if cut_short else "by t_end ="
        return done(Verdict.JAMMED, f"u(H) fell to {depth:.2g} of its peak, decaying like "
                    f"t^{qw[-1]:.3g} (faster than t^{Q_JAM:g}), {until} {t_b / relax:.3g} "
                    "relaxation times: a deep, fast arrest")
    if early and cut_short:
        return done(Verdict.UNDECIDED, f"the strain rate fell below the integrator's resolution "
                    f"at {t_b / relax:.3g} relaxation times, before the window could start at "
                    f"{MIN_WINDOW_START:g}; lower atol_rel")
    if early:
        return done(Verdict.UNDECIDED, f"horizon too short: the window starts at "
                    f"{t_a / relax:.3g} relaxation times, fewer than {MIN_WINDOW_START:g}; "
                    f"raise t_end above {MIN_WINDOW_START * 10 ** WINDOW_DECADES * relax:.3g}")
    if not same_sign:
        return done(Verdict.UNDECIDED, "the surface velocity changes sign in the window")
    if steep:
        return done(Verdict.JAMMED, f"u(H) decays like t^{qw[-1]:.2f} at the end, faster than "
                    f"t^{Q_JAM:g} over the whole window, not recovering: the jamming branch "
                    "(u ~ t⁻³)")
    if (abs(qw[-1]) <= Q_FLOW and rw[-1] <= Q_FLOW
            and abs(qw[-1]) <= abs(qw[0]) + SETTLED_SLACK and rw[-1] <= rw[0] + SETTLED_SLACK):
        return done(Verdict.FLOWING, f"u(H) = {uw[-1]:.4g} and the strain-rate profile change "
                    f"by less than {Q_FLOW:g} per e-fold of time at t_end, decreasingly: a "
                    "steady flow")
    if (Q_LEVEL <= qw[-1] <= 0.0 and qw[-1] - qw[0] >= RISE_MIN
            and np.all(np.diff(qw) >= -TREND_SLACK)):
        return done(Verdict.FLOWING, f"the decay of u(H) slows from t^{qw[0]:.2f} to "
                    f"t^{qw[-1]:.2f} (above t^{Q_LEVEL:g}), levelling off towards a steady flow")
    return done(Verdict.UNDECIDED, f"u(H) decays like t^{qw[-1]:.3g} at the end, between "
                f"jamming (t^{Q_JAM:g}) and steady (|q| ≤ {Q_FLOW:g}); raise t_end")


#: :func:`jamming_front`'s threshold on χ/tanh μζ and its heights y/H.
FRONT_LEVEL = 1e-2
FRONT_HEIGHTS = (0.0, 0.25, 0.5, 0.75)


def jamming_front(result: EvolveResult) -> dict:
    """When the distance to yield χ/tanh μζ first falls below FRONT_LEVEL at FRONT_HEIGHTS: a
    dict of ``level``, ``y_over_H``, ``t`` (crossing times, inf if not reached), ``base_first``
    (non-decreasing upwards, base reached) and ``base_is_closest_to_yield``."""
    dyn = result.dyn
    rel = result.chi_samples[:, :-1] / dyn.tanh
    x = dyn.y[:-1] / dyn.H
    nodes = sorted({int(np.argmin(np.abs(x - h))) for h in FRONT_HEIGHTS})
    below = rel < FRONT_LEVEL
    t_cross = np.where(below.any(axis=0), result.t_samples[np.argmax(below, axis=0)], math.inf)
    return dict(level=FRONT_LEVEL, y_over_H=x[nodes].tolist(), t=t_cross[nodes].tolist(),
                base_first=bool(np.isfinite(t_cross[0]) and np.all(t_cross[1:] >= t_cross[:-1])),
                base_is_closest_to_yield=bool(np.all(np.argmin(rel, axis=1) == 0)))


#: Spatial error estimate: re-runs on N // 2 and N // 4; not asymptotic below MIN_RATIO.
FINAL_QUANTITIES = ("u_surface", "T_base", "Delta_base", "u_exponent")
COARSENINGS = (2, 4)
MIN_N = COARSENINGS[-1] * MIN_INTERVALS
#: Multiplier of the extrapolated error (a layer still jamming converges at order ~1).
SAFETY = 2.5
#: Design order of the discretisation: observed ratios above 2^MAX_ORDER are capped.
MAX_ORDER = 2.0
MIN_RATIO = 1.5
DEFAULT_SPACE_RTOL = 1e-2


def final_quantities(result: EvolveResult) -> dict:
    """u(H), T(0), Δ(0) at t_end and q = d ln u(H)/d ln t at the last resolved sample."""
    state, resolved = result.states[-1], np.nonzero(result.resolved)[0]
    return {"u_surface": float(state.u[-1]), "T_base": float(state.T[0]),
            "Delta_base": float(state.Delta[0]),
            "u_exponent": float(result.log_slope[resolved[-1]]) if resolved.size else math.nan}


@dataclass(frozen=True)
class SpatialErrorEstimate(Outcome):
    """Estimated spatial error of a run on N intervals, per quantity against its scale."""

    rel_error_estimate: dict  # per quantity of FINAL_QUANTITIES: error / scale (NaN: none)
    values: dict              # per mesh size (a string, for JSON): the quantities on it
    observed_ratio: dict      # per quantity: d_2/d_1 (NaN when d_1 = 0)
    asymptotic: dict          # per quantity: whether the ratio reached MIN_RATIO
    rtol: float
    status: Status            # CONVERGED, TOLERANCE_NOT_MET or NOT_ESTIMATED
    seconds: float            # wall time of the estimate (its coarse runs)
    message: str
    scales: dict = field(default_factory=dict)    # per quantity: what its error is against
    verdicts: dict = field(default_factory=dict)  # per mesh size: the verdict on it

    def to_dict(self) -> dict:
        """The fields and the method, for the sidecar."""
        return {**asdict(self), "method": f"re-run on N/{COARSENINGS[0]} and N/{COARSENINGS[1]} "
                f"intervals; {SAFETY:g} d1/(r - 1) / scale, r = d2/d1 capped at 2^{MAX_ORDER:g};"
                f" not asymptotic below r = {MIN_RATIO:g} or for u_exponent (docs/evolve.md)"}


def extrapolated_error(f0: float, f1: float, f2: float, scale: float,
                       extrapolate: bool = True) -> tuple[float, float, bool]:
    """(error of f0 against ``scale``, r = d_2/d_1, r ≥ MIN_RATIO) from f0, f1, f2 on N, N/2,
    N/4 intervals (docs/evolve.md); ``extrapolate`` False: the wide rule at any ratio."""
    d1, d2 = abs(f0 - f1), abs(f1 - f2)
    ratio = d2 / d1 if d1 > 0 else math.nan
    if extrapolate and d1 > 0 and ratio >= MIN_RATIO:
        absolute, asymptotic = SAFETY * d1 / (min(ratio, 2.0 ** MAX_ORDER) - 1.0), True
    else:
        absolute, asymptotic = SAFETY * max(d1, d2) / (MIN_RATIO - 1.0), d1 == d2 == 0.0
    if scale == 0.0:
        return (0.0 if absolute == 0.0 else math.inf), ratio, asymptotic
    return absolute / scale, ratio, asymptotic


def estimate_spatial_error(run, N: int, fine: EvolveResult,
                           rtol: float = DEFAULT_SPACE_RTOL) -> SpatialErrorEstimate:
    """Estimate the spatial error of the run ``fine`` on N intervals by re-running on N/2, N/4
    (``run(n)``: the same problem on n intervals, an :class:`EvolveResult`) against ``rtol`` on
    each estimate over its scale; the verdict on N/2 must also agree with the fine one."""
    values, verdicts = {}, {}
    failure = f"needs N ≥ {MIN_N} (N/4 ≥ {MIN_INTERVALS} intervals)" if N < MIN_N else ""
    with Timer() as timer:
        try:
            for k in (1,) if failure else (1, *COARSENINGS):
                coarse = run(N // k) if k > 1 else fine
                values[str(N // k)] = final_quantities(coarse)
                verdicts[str(N // k)] = classify_arrest(coarse).verdict
        except SolverError as exc:
            failure = f"the run on {N // k} intervals failed ({exc})"
    # A field against its larger magnitude at t = 0 or t_end, an exponent against it or 1.
    first = fine.states[0]
    scales = {q: float(np.nanmax(np.abs([v, values[str(N)][q]]))) for q, v in zip(
        FINAL_QUANTITIES, (first.u[-1], first.T[0], first.Delta[0], 1.0))}
    if failure:
        nan = dict.fromkeys(FINAL_QUANTITIES, math.nan)
        return SpatialErrorEstimate(nan, values, nan, dict.fromkeys(FINAL_QUANTITIES, False),
                                    rtol, Status.NOT_ESTIMATED, timer.seconds,
                                    f"not estimated: {failure}", scales, verdicts)
    est, ratio, asym = {}, {}, {}
    for q in FINAL_QUANTITIES:
        est[q], ratio[q], asym[q] = extrapolated_error(
            *(values[str(N // k)][q] for k in (1, *COARSENINGS)), scales[q],
            extrapolate=q != "u_exponent")     # q wanders by ~1e-4 with the time steps
    # q also carries the time error: the integrator's rtol over one sample spacing in ln t.
    est["u_exponent"] = max(est["u_exponent"],
                            fine.settings["rtol"] * SAMPLES_PER_DECADE / math.log(10.0))
    worst = max(est, key=lambda q: -math.inf if math.isnan(est[q]) else est[q])
    agree = verdicts[str(N // COARSENINGS[0])] == verdicts[str(N)]
    met = est[worst] <= rtol or math.isnan(est[worst])
    status = Status.CONVERGED if met and agree else Status.TOLERANCE_NOT_MET
    message = (f"spatial error estimate (N = {N} against {N // COARSENINGS[0]} and "
               f"{N // COARSENINGS[1]}): largest {shown_against(est[worst], rtol)} in {worst} "
               f"(against {scales[worst]:.3g}), " + ("within" if met else "above")
               + f" the tolerance {rtol:g}" + ("" if agree else "; the verdict on "
               f"N/{COARSENINGS[0]} differs: {verdicts[str(N // COARSENINGS[0])]}"))
    return SpatialErrorEstimate(est, values, ratio, asym, rtol, status, timer.seconds, message,
                                scales, verdicts)


#: Integrator tolerances of the shear cell (T decays to ~1e-8 in an arrest run).
CELL_RTOL = 1e-10
CELL_ATOL = 1e-16
#: Generic initial state (Δ, Λ, T/σ), not tuned to the answer.
GENERIC_INITIAL_STATE = (0.0, 0.5, 1.0)
CELL_INTEGRATOR = "LSODA"


@dataclass(frozen=True)
class ShearCellRun(Outcome):
    """A trajectory of the uniform shear cell (ω = ζ |ε̇|), arrays of shape (n,)."""

    t: np.ndarray              # output times
    Delta: np.ndarray
    Lambda: np.ndarray
    T: np.ndarray
    strain_rate: np.ndarray
    status: Status             # CONVERGED (a run that stops early raises)
    message: str               # the integrator's message
    integrator: str = CELL_INTEGRATOR
    rtol: float = CELL_RTOL
    atol: float = CELL_ATOL


def integrate_shear_cell(theta_deg: float, sigma: float, params: STZParameters, t_end: float,
                         *, n_out: int = 200) -> ShearCellRun:
    """Integrate the uniform shear cell from a generic state to ``t_end``.

    Parameters
    ----------
    theta_deg : float — stress ratio as an angle, ζ = tan θ (degrees).
    sigma : float — shear stress σ > 0.
    t_end : float — final time (> 1).
    n_out : int — number of output times, log-spaced from 1 to ``t_end`` (plus t = 0).
    """
    zeta = float(stress_ratio(theta_deg))
    gamma, eps0, alpha = params.gamma, params.eps0, params.alpha

    def rhs(t, y):
        Delta, Lambda, T = y
        rate = float(strain_rate(T, Delta, Lambda, zeta, params))
        omega = zeta * abs(rate)
        return [(rate - gamma * omega * Delta) / eps0, gamma * omega * (1.0 - Lambda) / eps0,
                sigma * rate - alpha * max(T, 0.0) ** 1.5]

    t_eval = np.concatenate([[0.0], np.geomspace(1.0, t_end, n_out)])
    # LSODA warns before it stops: the warning goes into the one-line failure.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sol = solve_ivp(rhs, (0.0, t_end), np.multiply(GENERIC_INITIAL_STATE, (1, 1, sigma)),
                        method=CELL_INTEGRATOR, t_eval=t_eval, rtol=CELL_RTOL, atol=CELL_ATOL)
    if sol.status != 0:
        said = "".join(f" ({w.message})" for w in caught[:1])
        raise SolverError(f"shear-cell integration at θ = {theta_deg:g}°, σ = {sigma:g} "
                          f"stopped at t = {sol.t[-1]:.3g}: {sol.message}{said}",
                          status=Status.INTEGRATION_FAILED)
    Delta, Lambda, T = sol.y
    return ShearCellRun(sol.t, Delta, Lambda, T, strain_rate(T, Delta, Lambda, zeta, params),
                        Status.CONVERGED, str(sol.message))


def late_slope(t: np.ndarray, values: np.ndarray, t_from: float) -> float:
    """Least-squares slope of log|values| against log t for t ≥ ``t_from``."""
    late = np.asarray(t) >= t_from
    return regression.loglog_slope(np.asarray(t)[late], np.asarray(values)[late],
                                   magnitude=True)
