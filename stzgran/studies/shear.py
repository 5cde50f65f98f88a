"""The ``shear`` study: the uniform shear cell (scene 1) in closed form.

:func:`run_shear` computes the Coulomb angle Φ and, per angle, the cell's steady state;
:func:`write_shear` writes ``shear.csv`` (with angles) and the sidecar ``shear.json``.
There is no figure: the sidecar's ``"figures"`` list is empty, the convention of every
command.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from stzgran.model.stz import ShearCellState, coulomb_angle, shear_cell
from stzgran.parameters import STZParameters
from stzgran.studies.timing import Timer

#: How the numbers are computed, for the sidecar.
METHOD = "closed-form"


@dataclass(frozen=True)
class ShearStudy:
    """Everything ``stzgran shear`` reports.

    Attributes
    ----------
    params : STZParameters
    coulomb_angle_deg : float
        Φ (degrees).
    states : tuple of ShearCellState
        One per angle, in the order given.
    wall_time_s : float
        Wall time of the computation (s).
    """

    params: STZParameters
    coulomb_angle_deg: float
    states: tuple[ShearCellState, ...]
    wall_time_s: float

    @property
    def rows(self) -> list[dict]:
        """One row per angle: the CSV's rows and the sidecar's ``states``."""
        return [asdict(s) for s in self.states]

    @property
    def results(self) -> dict:
        """The sidecar's ``results`` (also printed by ``--json``)."""
        return {"coulomb_angle_deg": self.coulomb_angle_deg, "states": self.rows}

    @property
    def summary(self) -> tuple[str, ...]:
        """The lines printed on stdout: Φ, then one line per angle."""
        p = self.params
        lines = [f"Coulomb angle Φ = {self.coulomb_angle_deg:.6f}° (γ = {p.gamma:g}, "
                 f"μ = {p.mu:g})"]
        for s in self.states:
            if s.flows:
                lines.append(f"θ = {s.theta_deg:g}°: ζ = {s.zeta:.6g} > tan Φ, flows; "
                             f"Δ = {s.Delta:.6g}, T/σ = {s.temperature_per_stress:.6g}, "
                             f"ε̇/√σ = {s.strain_rate_per_sqrt_stress:.6g}")
            else:
                lines.append(f"θ = {s.theta_deg:g}°: ζ = {s.zeta:.6g} ≤ tan Φ, jammed "
                             "(no steady flow)")
        return tuple(lines)


def run_shear(thetas, params: STZParameters) -> ShearStudy:
    """Coulomb angle and the shear cell's steady state at each angle.

    Parameters
    ----------
    thetas : sequence of float
        Stress ratios as angles, ζ = tan θ (degrees); may be empty.
    params : STZParameters
    """
    with Timer() as timer:
        phi = coulomb_angle(params)
        states = tuple(shear_cell(t, params) for t in thetas)
    return ShearStudy(params, phi, states, timer.seconds)


def write_shear(result: ShearStudy, out_dir) -> list:
    """Write ``shear.csv`` (when there are angles) and ``shear.json`` into ``out_dir``,
    together or not at all; return the paths written."""
    from stzgran.io.output import OutputSet, sidecar
    from stzgran.plotting.figures import add_figures

    rows = result.rows
    with OutputSet(out_dir) as out:
        if rows:
            import pandas as pd

            out.write_csv("shear.csv", pd.DataFrame(rows))
        out.write_json("shear.json", add_figures(sidecar(
            "shear", result.params, method=METHOD, wall_time_s=result.wall_time_s,
            results=result.results)))
    return out.written
