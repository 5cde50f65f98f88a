"""The ``shear`` study: Φ and the uniform shear cell's state per angle (docs/shear.md)."""

from dataclasses import dataclass

from stzgran.budget import Timer
from stzgran.model import ShearCellState, coulomb_angle, shear_cell
from stzgran.parameters import STZParameters
from stzgran.status import Outcome, Status
from stzgran.studies import write_study


@dataclass(frozen=True)
class ShearStudy(Outcome):
    """Everything ``stzgran shear`` reports: Φ (degrees) and one state per angle."""

    params: STZParameters
    coulomb_angle_deg: float
    states: tuple[ShearCellState, ...]
    wall_time_s: float
    status: Status = Status.OK
    message: str = "closed form"
    warnings: tuple = ()

    @property
    def results(self) -> dict:
        return {"coulomb_angle_deg": self.coulomb_angle_deg,
                "states": [s._asdict() for s in self.states]}

    @property
    def summary(self) -> tuple[str, ...]:
        p = self.params
        return (f"Coulomb angle Φ = {self.coulomb_angle_deg:.6f}° (γ = {p.gamma:g}, μ = {p.mu:g})",
                *(f"θ = {s.theta_deg:g}°: ζ = {s.zeta:.6g} " + (
                    f"> tan Φ, flows; Δ = {s.Delta:.6g}, T/σ = {s.temperature_per_stress:.6g}, "
                    f"ε̇/√σ = {s.strain_rate_per_sqrt_stress:.6g}" if s.flows
                    else "≤ tan Φ, jammed (no steady flow)") for s in self.states))

def run_shear(thetas, params: STZParameters) -> ShearStudy:
    """Φ and the shear cell's state at each angle ``thetas`` (degrees, ζ = tan θ)."""
    with Timer() as timer:
        phi = coulomb_angle(params)
        states = tuple(shear_cell(t, params) for t in thetas)
    return ShearStudy(params, phi, states, timer.seconds)


def write_shear(result: ShearStudy, out_dir) -> list:
    """Write ``shear.csv`` (when there are angles) and ``shear.json``; the paths written."""
    rows = result.results["states"]
    return write_study(out_dir, "shear", result, method="closed-form",
                       csv=(rows, list(rows[0])) if rows else None)
