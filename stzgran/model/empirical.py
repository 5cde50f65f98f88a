"""SHIM (removed at integration): these names now live in stzgran.model."""
from stzgran.model import (  # noqa: F401
    EMPIRICAL_FORMULA, EMPIRICAL_SOURCE, EXPONENTIAL_FORMULA, EXPONENTIAL_SOURCE,
    FORTERRE_POULIQUEN_2003, NGF_FORMULA, NGF_GLASS_BEADS, NGF_GLASS_BEADS_SOURCE, NGF_SOURCE,
    POULIQUEN_FORTERRE_2002, empirical_hstop, exponential_hstop, ngf_hstop)
