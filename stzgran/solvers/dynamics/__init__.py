"""Time-dependent STZ equations on the inclined layer, and the dynamic jamming verdict.

Modules, in the order a run uses them:

:mod:`.system`
    The method-of-lines ODE system (:class:`LayerDynamics`: right-hand side and exact
    block-tridiagonal Jacobian, with ω carried as a fast unknown) and the physical fields
    of a state (:class:`LayerState`). Its docstring states the equations and unknowns.
:mod:`.dense`
    :class:`DenseLayerDynamics`, the same equations with ω = K_ℓ[ω0] exact (the dense
    baseline of the tests and the benchmark).
:mod:`.initial`
    Initial states: mean-field flow, perturbed jammed state, a steady profile mapped on.
:mod:`.integration`
    :func:`evolve` (scipy BDF/Radau), :class:`EvolveResult`, the size and horizon limits
    (:func:`check_sizes`) and the observables the verdict reads.
:mod:`.verdict`
    :func:`classify_arrest`: flowing, jammed or undecided, from the decay law of u(H),
    and its thresholds.
:mod:`.front`
    :func:`jamming_front`: when each height reaches its yield condition.
:mod:`.spatial_error`
    The spatial discretisation error of a run's final state (re-runs on N/2 and N/4).

Reference: A. Lemaître, Phys. Rev. Lett. 89, 064303 (2002).
"""

from stzgran.solvers.dynamics.system import (DEFAULT_N, DEFAULT_PHI_REG, DEFAULT_TAU_REL,
                                             MIN_MU_ZETA, UNKNOWNS,
                                             LayerDynamics, LayerState)
from stzgran.solvers.dynamics.dense import DenseLayerDynamics
from stzgran.solvers.dynamics.initial import (DEFAULT_PERTURBATION, INITIAL_STATES,
                                              STEADY_SOURCE_FACTOR, initial_fields,
                                              jammed_initial_state, profile_initial_state,
                                              steady_initial_state, uniform_initial_state)
from stzgran.solvers.dynamics.integration import (DEFAULT_ATOL_REL, DEFAULT_RTOL,
                                                  FIRST_OUTPUT_FRACTION, MAX_N, MAX_N_OUT,
                                                  MAX_SNAPSHOT_ROWS, MAX_T_END,
                                                  RESOLUTION_FACTOR, SAMPLES_PER_DECADE,
                                                  EvolveResult, _check_horizon, check_sizes,
                                                  evolve)
from stzgran.solvers.dynamics.verdict import (DEEP_DECAY, DEEP_WINDOW_START,
                                              MIN_WINDOW_START, Q_FLOW, Q_JAM, Q_LEVEL,
                                              RISE_MIN, SETTLED_SLACK, TREND_SLACK,
                                              WINDOW_DECADES, ArrestVerdict, classify_arrest)
from stzgran.solvers.dynamics.front import FRONT_LEVEL, jamming_front

__all__ = [
    "UNKNOWNS", "DEFAULT_N", "DEFAULT_TAU_REL", "DEFAULT_PHI_REG",
    "MIN_MU_ZETA", "LayerState", "LayerDynamics", "DenseLayerDynamics",
    "DEFAULT_PERTURBATION", "INITIAL_STATES", "STEADY_SOURCE_FACTOR", "initial_fields",
    "uniform_initial_state",
    "jammed_initial_state", "profile_initial_state", "steady_initial_state",
    "DEFAULT_RTOL", "DEFAULT_ATOL_REL", "RESOLUTION_FACTOR", "SAMPLES_PER_DECADE",
    "FIRST_OUTPUT_FRACTION", "MAX_T_END", "MAX_N_OUT", "MAX_SNAPSHOT_ROWS", "MAX_N",
    "EvolveResult", "check_sizes", "evolve", "_check_horizon",
    "WINDOW_DECADES", "MIN_WINDOW_START", "DEEP_WINDOW_START", "DEEP_DECAY", "Q_JAM",
    "Q_FLOW", "Q_LEVEL", "RISE_MIN", "TREND_SLACK", "SETTLED_SLACK", "ArrestVerdict",
    "classify_arrest", "FRONT_LEVEL", "jamming_front",
]
