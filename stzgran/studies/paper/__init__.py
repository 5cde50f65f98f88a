"""Every result of Lemaître (2002), recomputed and judged; and Pouliquen's flow rule.

Each ``statement_*`` function takes the model's parameters and the study's settings,
computes what the paper states by a method *independent* of the formula the paper gives
wherever one exists (integrating the time-dependent equations rather than evaluating the
closed-form steady state, solving the nonlocal problem rather than the local one, using a
numerical H_stop method rather than the exact threshold), and returns a
:class:`~stzgran.studies.records.Statement` whose verdict follows from its checks. One
module per statement:

- :mod:`.coulomb`: the shear cell's Coulomb criterion of yield;
- :mod:`.bagnold`: Bagnold's scaling of the shear cell;
- :mod:`.thick_layer`: the thick-layer (H ≫ ℓ) laws of T and u;
- :mod:`.fig1_profiles`: Fig. 1(a–c), the nonlocal profiles and the features of Δ;
- :mod:`.fig1d_hstop`: Fig. 1(d), H_stop(θ) against a reference table, and the fit;
- :mod:`.hstop_independence`: H_stop does not depend on E0 and α;
- :mod:`.flow_rule`: Pouliquen's flow rule for the model's steady flows;
- :mod:`.velocity_scale`: ū and β scale as E0^{3/2}/√α.

:mod:`.settings` holds the grids (:class:`PaperSettings`); :func:`run_paper`
(:mod:`.runner`) runs them all; :func:`write_paper` (:mod:`.writer`) writes, inside one
:class:`~stzgran.io.output.OutputSet`, one CSV + PNG + JSON sidecar per statement, the
overview ``paper.csv``, ``summary.md`` (generated from the records) and ``paper.json``.

Units: ρg = 1 and ρ = 1, so g = 1 wherever √(gH) appears; lengths in the unit of ℓ
(bead diameters with the paper's ℓ); angles in degrees.
"""

from stzgran.analysis.features import flow_rule_fit
from stzgran.studies.paper.bagnold import statement_bagnold
from stzgran.studies.paper.coulomb import statement_coulomb
from stzgran.studies.paper.fig1_profiles import statement_fig1_profiles
from stzgran.studies.paper.fig1d_hstop import statement_fig1d_hstop
from stzgran.studies.paper.flow_rule import statement_flow_rule
from stzgran.studies.paper.hstop_independence import statement_hstop_independence
from stzgran.studies.paper.runner import (STATEMENTS, PaperReport, check_study_angles,
                                          run_paper)
from stzgran.studies.paper.settings import PaperSettings, paper_settings
from stzgran.studies.paper.thick_layer import statement_thick_layer
from stzgran.studies.paper.velocity_scale import statement_velocity_scale
from stzgran.studies.paper.writer import (draw_statement, overview_table, summary_markdown,
                                          write_paper)

__all__ = ["STATEMENTS", "PaperReport", "PaperSettings", "check_study_angles",
           "draw_statement", "flow_rule_fit", "overview_table", "paper_settings",
           "run_paper", "statement_bagnold", "statement_coulomb", "statement_fig1_profiles",
           "statement_fig1d_hstop", "statement_flow_rule", "statement_hstop_independence",
           "statement_thick_layer", "statement_velocity_scale", "summary_markdown",
           "write_paper"]
