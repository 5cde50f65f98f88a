"""stzgran: the jamming phase diagram H_stop(θ) of dense granular flow from STZ theory.

The model is A. Lemaître, "The origin of a repose angle: kinetics of rearrangement for
granular materials", Phys. Rev. Lett. 89, 064303 (2002).

The package is layered, and imports point one way (down the list):

``stzgran.cli``        command line: parses, calls, reports
``stzgran.io``         configuration files, reference data, CSV/JSON/PNG output
``stzgran.numerics``   kernel, solvers, root finding
``stzgran.model.stz``    rates, stresses, closed-form solutions
``stzgran.parameters`` the model's parameter set and its validation
``stzgran.errors``     the exceptions every layer raises

This module imports nothing heavy, so that ``stzgran --help`` stays instant.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
