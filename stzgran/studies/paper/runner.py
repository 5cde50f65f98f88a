"""Run the paper study: every statement in the summary's order, into a :class:`PaperReport`."""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

from stzgran.errors import InputError
from stzgran.model.stz import coulomb_angle
from stzgran.parameters import STZParameters
from stzgran.studies.paper.bagnold import statement_bagnold
from stzgran.studies.paper.coulomb import statement_coulomb
from stzgran.studies.paper.fig1_profiles import statement_fig1_profiles
from stzgran.studies.paper.fig1d_hstop import statement_fig1d_hstop
from stzgran.studies.paper.flow_rule import statement_flow_rule
from stzgran.studies.paper.hstop_independence import statement_hstop_independence
from stzgran.studies.paper.settings import PaperSettings
from stzgran.studies.paper.thick_layer import statement_thick_layer
from stzgran.studies.paper.velocity_scale import SCALING_POINTS, statement_velocity_scale

#: The statements in the order of the summary.
STATEMENTS = (statement_coulomb, statement_bagnold, statement_thick_layer,
              statement_fig1_profiles, statement_fig1d_hstop, statement_hstop_independence,
              statement_flow_rule, statement_velocity_scale)


@dataclass(frozen=True)
class PaperReport:
    """All statements of one run, with the parameters and settings used.

    Attributes
    ----------
    params : STZParameters
    settings : PaperSettings
    statements : sequence of Statement
        In the summary's order.
    wall_time_s : float
        Time the whole run took (s).
    """

    params: STZParameters
    settings: PaperSettings
    statements: tuple
    wall_time_s: float


def check_study_angles(params: STZParameters, settings: PaperSettings) -> None:
    """Refuse parameters whose Coulomb angle lies above the study's fixed angles.

    The paper's statements about flows are made at fixed angles (Fig. 1 at 24°, the
    flow-rule grid from 20°); below Φ no layer flows at any height, so those statements
    would have no flow to look at.

    Raises
    ------
    InputError
        If Φ ≥ the smallest such angle.
    """
    angles = (*settings.bagnold_thetas_deg, settings.thick_theta_deg,
              settings.profile_theta_deg, *settings.independence_thetas_deg,
              *settings.flow_thetas_deg, *(t for t, _ in SCALING_POINTS))
    phi = coulomb_angle(params)
    if phi >= min(angles):
        raise InputError(
            f"with these parameters the Coulomb angle Φ = {phi:.4g}° is not below the "
            f"study's angles ({min(angles):g}° to {max(angles):g}°, where the paper's "
            "flows are): no layer would flow; choose γ, μ with Φ below them")
    # The Coulomb statement integrates the cell at Φ ± each margin: Φ − margin must be
    # an angle.
    margin = max(settings.coulomb_margins_deg)
    if phi - margin <= 0.0:
        raise InputError(
            f"with these parameters the Coulomb angle Φ = {phi:.4g}° is within "
            f"{margin:g}° of 0°: the Coulomb statement needs the angle Φ − {margin:g}° "
            "below it; choose γ, μ with a larger Φ (Φ grows as γ μ falls)")


def run_paper(params: STZParameters, settings: PaperSettings, statements=STATEMENTS,
              on_statement=None) -> PaperReport:
    """Compute every statement (after :func:`check_study_angles`).

    Parameters
    ----------
    statements : sequence of callables
        ``f(params, settings) -> Statement`` (default: all, in the summary's order).
    on_statement : callable, optional
        Called with each function before it runs (progress reporting).
    """
    check_study_angles(params, settings)
    start = time.perf_counter()
    out = []
    for func in statements:
        if on_statement is not None:
            on_statement(func)
        t0 = time.perf_counter()
        st = func(params, settings)
        if st.is_computed:
            st = replace(st, wall_time_s=time.perf_counter() - t0)
            st.verdict  # a computed statement without checks is a bug: fail here, early
        out.append(st)
    return PaperReport(params, settings, tuple(out), time.perf_counter() - start)
