"""The registry of H_stop methods: the only list of them.

The command line (``stzgran hstop --method``, ``stzgran bench --methods``), the bench study
and the tests read the names from here. Importing this module loads nothing heavy, so
``--help`` can list the methods without numpy.
"""

#: Every method, in the order bench reports them.
METHOD_NAMES = ("exact", "exact-bisection", "linear", "nonlinear", "fixed-point", "dynamic")
#: The methods ``stzgran hstop --method`` offers (exact-bisection is the exact predicate
#: under the root finder, a check of the root finder; fixed-point is bench's baseline).
CLI_METHOD_NAMES = ("exact", "linear", "nonlinear", "dynamic")
#: The methods that give a flows/jams verdict at one height (bench's stability map).
VERDICT_METHOD_NAMES = ("linear", "nonlinear", "fixed-point", "dynamic")
#: The method ``stzgran hstop`` uses by default.
DEFAULT_METHOD = "exact"
