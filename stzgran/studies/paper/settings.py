"""The grids and horizons of the paper study: :class:`PaperSettings` and its two presets."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from stzgran.solvers.steady import MAX_NEWTON_ITER


@dataclass(frozen=True)
class PaperSettings:
    """Grids and horizons of the study. :func:`paper_settings` gives the two presets.

    Attributes
    ----------
    quick : bool
        Reduced version (fewer angles, heights and stresses), for tests.
    coulomb_margins_deg : tuple of float
        The shear cell is integrated at θ = Φ ± each margin.
    coulomb_t_end : float
        Horizon of those integrations (σ = 1 units).
    bagnold_thetas_deg : tuple of float
        Angles (ζ = tan θ) of the Bagnold runs.
    bagnold_sigmas : tuple of float
        Shear stresses of the Bagnold runs.
    bagnold_t_end : float
        Horizon at σ = 1; at σ it is scaled by 1/√σ (the model's time scales with 1/√σ).
    thick_theta_deg : float
        Angle of the thick-layer study.
    thick_heights : tuple of float
        Heights (≫ ℓ) of the thick-layer study, increasing.
    steady_N : int
        Mesh intervals of every nonlocal steady solve (composite mesh). From 1000 to
        4000 intervals ū changes by ≤ 1.6e-5, β by ≤ 1e-6, the sizes of Δ's features by
        < 1 % and no verdict changes (docs/paper.md).
    steady_max_iter : int
        Newton iteration cap of those solves (a solve that reaches it stops the study).
    profile_theta_deg : float
        Angle of Fig. 1(a–c).
    profile_heights : tuple of float
        Heights of Fig. 1(a–c).
    hstop_thetas_deg : tuple of float
        Angles of the H_stop(θ) curve (those ≤ Φ are dropped).
    independence_thetas_deg : tuple of float
        Angles at which H_stop is computed for several (E0, α).
    independence_sets : tuple of (float, float)
        The (E0, α) pairs.
    independence_rtol : float
        Relative tolerance of the H_stop root finder there.
    flow_thetas_deg : tuple of float
        Angles of the flow-rule grid.
    flow_ratios : tuple of float
        Heights of the flow-rule grid, as H/H_stop(θ) (all > 1).
    scaling_E0, scaling_alpha : tuple of float
        Values of E0 (at α = 1) and of α (at E0 = 1) of the velocity-scale study.
    """

    quick: bool = False
    coulomb_margins_deg: tuple = (1.0, 0.25, 0.1)
    coulomb_t_end: float = 1e7
    bagnold_thetas_deg: tuple = (20.0, 24.0, 30.0)
    bagnold_sigmas: tuple = tuple(np.geomspace(0.1, 10.0, 9).tolist())
    bagnold_t_end: float = 1e4
    thick_theta_deg: float = 24.0
    thick_heights: tuple = (20.0, 40.0, 80.0, 160.0, 320.0, 640.0)
    steady_N: int = 1000
    steady_max_iter: int = MAX_NEWTON_ITER
    profile_theta_deg: float = 24.0
    profile_heights: tuple = (5.0, 10.0, 20.0, 40.0)
    hstop_thetas_deg: tuple = tuple(np.arange(18.0, 32.001, 0.25).tolist())
    independence_thetas_deg: tuple = (21.0, 24.0, 30.0)
    independence_sets: tuple = ((1.0, 1.0), (0.1, 1.0), (10.0, 1.0), (1.0, 0.1),
                                (1.0, 10.0), (5.0, 0.2))
    independence_rtol: float = 1e-10
    flow_thetas_deg: tuple = (20.0, 21.0, 22.0, 24.0, 26.0, 28.0, 30.0)
    flow_ratios: tuple = (1.1, 1.25, 1.5, 2.0, 3.0, 5.0, 8.0, 12.0, 20.0)
    scaling_E0: tuple = (0.5, 1.0, 2.0, 4.0)
    scaling_alpha: tuple = (0.25, 1.0, 4.0)

    def to_dict(self) -> dict:
        return asdict(self)


def paper_settings(quick: bool = False) -> PaperSettings:
    """The full study, or the reduced one (``quick``) used by the tests."""
    if not quick:
        return PaperSettings()
    return PaperSettings(quick=True, coulomb_margins_deg=(1.0,), coulomb_t_end=1e6,
                         bagnold_thetas_deg=(24.0,), bagnold_sigmas=(0.1, 1.0, 10.0),
                         thick_heights=(40.0, 80.0, 160.0, 320.0),
                         hstop_thetas_deg=tuple(np.arange(18.0, 32.001, 1.0).tolist()),
                         independence_thetas_deg=(24.0,),
                         independence_sets=((1.0, 1.0), (10.0, 1.0), (1.0, 10.0)),
                         independence_rtol=1e-8,
                         flow_thetas_deg=(21.0, 24.0, 28.0), flow_ratios=(1.5, 3.0, 8.0),
                         scaling_E0=(1.0, 4.0), scaling_alpha=(1.0, 4.0))
