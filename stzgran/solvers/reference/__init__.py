"""Independent high-order reference for the steady nonlocal profile on an incline.

It exists to measure the errors of :mod:`stzgran.solvers.steady` and shares no
discretisation with it. The solver is :mod:`.solver` (:func:`reference_profile`), its
formulation :mod:`.model`, its quadrature :mod:`.nystrom`, and its independent checks
(solve_bvp on the ODE form) :mod:`.bvp`. It needs mpmath (``pip install 'stzgran[test]'``).
"""

from stzgran.solvers.reference.solver import (LADDER, ReferenceResult, reference_profile,
                                              reference_quantities)

__all__ = ["LADDER", "ReferenceResult", "reference_profile", "reference_quantities"]
