"""The ``shear`` study: the uniform shear cell (scene 1) in closed form.

:func:`run_shear` computes the Coulomb angle Φ and, per angle, the cell's steady state;
:func:`write_shear` writes ``shear.csv`` (with angles) and the sidecar ``shear.json``,
whose ``"figures"`` list is empty (there is no figure).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

from stzgran.budget import Timer
from stzgran.model import ShearCellState, coulomb_angle, shear_cell
from stzgran.parameters import STZParameters
from stzgran.status import Outcome, Status


@dataclass(frozen=True)
class ShearStudy(Outcome):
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
    status : Status
        ``closed-form``: nothing is iterated.
    message : str
    """

    params: STZParameters
    coulomb_angle_deg: float
    states: tuple[ShearCellState, ...]
    wall_time_s: float
    status: Status = Status.CLOSED_FORM
    message: str = "closed form"
    warnings: tuple = ()

    @property
    def results(self) -> dict:
        """The sidecar's ``results`` (also printed by ``--json``)."""
        return {"coulomb_angle_deg": self.coulomb_angle_deg,
                "states": [asdict(s) for s in self.states]}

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

    with OutputSet(out_dir) as out:
        if result.states:
            out.write_rows("shear.csv", result.results["states"],
                           [f.name for f in fields(ShearCellState)])
        out.write_json("shear.json", add_figures(sidecar(
            "shear", result.params, method="closed-form", status=Status.OK,
            wall_time_s=result.wall_time_s, results=result.results)))
    return out.written
