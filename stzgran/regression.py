"""Least-squares fits: log-log slopes, power laws, and proportionality with its standard error."""

import math
from collections import namedtuple
from dataclasses import dataclass

import numpy as np


def loglog_slope(x, y, *, magnitude: bool = False) -> float:
    """Slope of ln y on ln x over x > 0 and finite y > 0 (``magnitude``: |y|); NaN if < 2."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    y = np.abs(y) if magnitude else y
    with np.errstate(invalid="ignore"):
        usable = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    if usable.sum() < 2:
        return math.nan
    return float(np.polyfit(np.log(x[usable]), np.log(y[usable]), 1)[0])


#: y ≈ prefactor · x^exponent, fitted on (log x, log y).
PowerLawFit = namedtuple("PowerLawFit", ("exponent", "prefactor"))


def power_law_fit(x, y) -> PowerLawFit:
    """Fit y = a x^b on the logarithms, shape (n,): x > 0 not all equal (y ≤ 0: NaN results)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if np.any(~np.isfinite(y)) or np.any(y <= 0):
        return PowerLawFit(math.nan, math.nan)
    slope, intercept = np.polyfit(np.log(x), np.log(y), 1)
    return PowerLawFit(float(slope), math.exp(intercept))


@dataclass(frozen=True)
class ProportionalFit:
    """y ≈ β x through the origin: slope ``beta`` and its standard error, the RMS of
    y/(β x) − 1 (``relative_scatter``) over ``n`` points."""

    beta: float
    beta_se: float
    relative_scatter: float
    n: int


def proportional_fit(x, y) -> ProportionalFit:
    """Fit y = β x through the origin, x > 0 and y of shape (n ≥ 2,): β = Σxy/Σx²,
    se(β) = s/√Σx², s² = Σ(y − βx)²/(n − 1)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    sxx = float(np.sum(x * x))
    beta = float(np.sum(x * y) / sxx)
    se = math.sqrt(float(np.sum((y - beta * x) ** 2)) / (x.size - 1) / sxx)
    rel = y / (beta * x) - 1.0 if beta != 0 else np.full_like(x, math.inf)
    return ProportionalFit(beta, se, float(np.sqrt(np.mean(rel ** 2))), int(x.size))
