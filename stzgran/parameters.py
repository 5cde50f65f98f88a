"""The STZ model's parameter set.

Units follow the project's conventions (docs/conventions.md, "Units and conventions"): ρg = 1, lengths
in the unit of the data being compared (bead diameters d by default), so ``ell`` is the
STZ size in that unit. ``E0`` and ``alpha`` set the velocity and temperature scales and do
not enter H_stop; ``eps0`` is the fabric's time scale and does not enter any steady state.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace

from stzgran.errors import InputError

#: Parameter names with a one-line meaning each (used in messages and ``--help``).
PARAMETER_DOCS = {
    "gamma": "STZ creation/annihilation coefficient γ (dimensionless)",
    "mu": "stress sensitivity μ of the rearrangement rates (dimensionless)",
    "ell": "STZ size ℓ, range of the nonlocal creation kernel (length unit of H)",
    "E0": "rate prefactor E0 (sets the velocity scale)",
    "alpha": "collisional dissipation coefficient α (sets the temperature scale)",
    "eps0": "fabric time scale ε0 (dynamics only)",
}


@dataclass(frozen=True)
class STZParameters:
    """Parameters of Lemaître's STZ model of dense granular flow.

    The defaults are the paper's parameters, and this is their one home: (γ, μ, ℓ) its
    fit of Fig. 1(d), with E0 = α = ε0 = 1 (they set scales the paper does not fit).
    Every value must be finite and positive.

    Attributes
    ----------
    gamma : float
        γ, STZ creation/annihilation coefficient (dimensionless).
    mu : float
        μ, stress sensitivity of the rates R± ∝ exp(±μ σ/P) (dimensionless).
    ell : float
        ℓ, STZ size: the range of the exponential creation kernel (length).
    E0 : float
        E0, prefactor of the strain rate (velocity scale).
    alpha : float
        α, dissipation coefficient in dT/dt = σ ε̇ − α T^{3/2}.
    eps0 : float
        ε0, time scale of the fabric equations for Δ and Λ.
    """

    gamma: float = 10.23
    mu: float = 0.98
    ell: float = 0.99
    E0: float = 1.0
    alpha: float = 1.0
    eps0: float = 1.0

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise InputError(
                    f"parameter {f.name} must be a number, got {value!r}"
                ) from None
            if not math.isfinite(number) or number <= 0.0:
                raise InputError(
                    f"parameter {f.name} must be finite and positive, got {value!r}"
                )
            object.__setattr__(self, f.name, number)

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The parameter names, in declaration order."""
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_mapping(cls, mapping, base: "STZParameters | None" = None) -> "STZParameters":
        """Build a parameter set from a mapping, rejecting unknown keys.

        Parameters
        ----------
        mapping : Mapping[str, float]
            Parameter values by name; missing names keep the value of ``base``.
        base : STZParameters, optional
            Values for the names ``mapping`` leaves out (default: the paper's).
        """
        base = base if base is not None else cls()
        unknown = sorted(set(mapping) - set(cls.names()))
        if unknown:
            raise InputError(
                f"unknown parameter {unknown[0]!r}; known parameters are "
                + ", ".join(cls.names())
            )
        return replace(base, **dict(mapping))

    def with_(self, **changes) -> "STZParameters":
        """A copy with some values changed (validated like the constructor)."""
        return self.from_mapping(changes, base=self)

    def to_dict(self) -> dict:
        """The parameters as a plain ``{name: float}`` dict (for sidecars)."""
        return asdict(self)


#: Usable range of every parameter given on the command line or in a config file (the
#: library itself takes any finite positive value). The model's scales are products of
#: a few parameters (T ~ σ E0 K/α, ε̇ ~ (E0 K)^{3/2}/√α, relaxation times ε0/(γ ω) and
#: 1/(α √T)); the time integrator resolves them all at once, and beyond ~1e±8 the ratio
#: of its fastest to its slowest time scale approaches 1/ε_machine. Measured with
#: ``stzgran evolve`` (θ = 24°, H = 1.5): γ = 1e8, ε0 = 1e-8, E0 = 1e8, α = 1e8 run in
#: 48–923 steps; γ = 1e308 and ε0 = 1e-300 make the BDF Newton matrix exactly singular,
#: μ = 1e-300 underflows the temperature scale to 0.
USABLE_RANGE = (1e-8, 1e8)


def check_usable(params: STZParameters, source: str = "") -> STZParameters:
    """``params`` if every value lies in :data:`USABLE_RANGE`, else an InputError naming
    the first that does not (``source``, e.g. a config file, is named in the message)."""
    lo, hi = USABLE_RANGE
    for name in STZParameters.names():
        value = getattr(params, name)
        if not lo <= value <= hi:
            where = f" ({source})" if source else ""
            raise InputError(
                f"parameter {name} = {value:g}{where} is outside the usable range "
                f"{lo:g} … {hi:g}: beyond it the model's rates and time scales leave double "
                "precision; give a value in that range")
    return params


#: The paper's parameter set (Lemaître 2002, Fig. 1(d)): the defaults.
PAPER_PARAMETERS = STZParameters()
#: The parameters H_stop depends on, which the paper fits to H_stop data (Fig. 1(d)):
#: E0 and α set the velocity and temperature scales and ε0 the fabric's time scale, and
#: none of them enters the threshold.
HSTOP_PARAMETERS = ("gamma", "mu", "ell")
