"""Checks of an H_stop table before it is fitted: size limits, an uncertainty column, and
sanity warnings (one line each; the fit goes on).

Size: a table is read whole and each model evaluation is O(n), but the leave-one-out
scores and the profile of μ refit it many times, so ``stzgran fit`` accepts at most
:data:`MAX_TABLE_BYTES` of file and :data:`MAX_TABLE_ROWS` rows (far beyond any measured
H_stop table, which has tens of points) and names the size of a larger one.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stzgran.errors import InputError

#: Largest data file read (bytes): 5 MB is ~250 000 rows of "θ,H" (20 bytes a row).
MAX_TABLE_BYTES = 5_000_000
#: Most rows fitted: every fit is O(rows), and this keeps ``stzgran fit`` within seconds.
MAX_TABLE_ROWS = 100_000
#: Below this every angle looks like radians (a table in degrees of H_stop starts near
#: 20°; 1 rad = 57°, so radians put every angle below ~1.5).
RADIANS_SUSPECT_DEG = 1.0
#: Heights spanning more decades than this (max/min) are suspicious: measured H_stop
#: tables span one to two decades.
MAX_DECADES = 6.0
#: Heights at one angle disagreeing by more than this factor (max/min) are inconsistent:
#: replicate H_stop measurements scatter by ~10-20 %, not by a factor 2.
DUPLICATE_RATIO = 2.0


def check_file_size(path) -> None:
    """Refuse a data file larger than :data:`MAX_TABLE_BYTES`, naming its size."""
    if path is None:
        return
    p = Path(path)
    if p.is_file() and p.stat().st_size > MAX_TABLE_BYTES:
        raise InputError(f"data file {str(p)!r} is {p.stat().st_size / 1e6:.1f} MB; "
                         f"stzgran fit reads tables up to {MAX_TABLE_BYTES / 1e6:g} MB "
                         f"({MAX_TABLE_ROWS} rows): thin or bin the table first")


def check_rows(n: int, source) -> None:
    if n > MAX_TABLE_ROWS:
        raise InputError(f"data file {str(source)!r} has {n} rows; stzgran fit fits at "
                         f"most {MAX_TABLE_ROWS}: thin or bin the table first")


def check_distinct_columns(**columns) -> None:
    """Refuse a column named for two roles (e.g. --theta-col H --hstop-col H)."""
    seen = {}
    for option, name in columns.items():
        if name is None:
            continue
        if name in seen:
            raise InputError(f"column {name!r} is named by both --{seen[name]} and "
                             f"--{option}; each role needs its own column")
        seen[name] = option


def load_sigma(path, column: str, n: int) -> np.ndarray:
    """Absolute uncertainties of H_stop from ``column`` of the CSV at ``path``, shape (n,).

    Raises
    ------
    InputError
        Missing column, a cell that is not a finite number, or σ ≤ 0.
    """
    import pandas as pd

    frame = pd.read_csv(path, dtype=str, skipinitialspace=True, keep_default_na=False)
    frame.columns = [str(c).strip() for c in frame.columns]
    where = f"data file {str(path)!r}"
    if column not in frame.columns:
        raise InputError(f"{where} has no column {column!r} (columns: "
                         f"{', '.join(frame.columns)}); choose one with --sigma-col")
    values = pd.to_numeric(frame[column], errors="coerce").to_numpy(dtype=float)
    if values.size != n:
        raise InputError(f"{where}: column {column!r} has {values.size} rows, not {n}")
    bad = ~np.isfinite(values)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise InputError(f"{where}, column {column!r}, row {row + 2}: "
                         f"{frame[column].iloc[row]!r} is not a finite number")
    bad = values <= 0
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise InputError(f"{where}, column {column!r}, row {row + 2}: σ = {values[row]:g} "
                         "must be positive (an uncertainty of H_stop, in its unit)")
    return values


def sanity_warnings(theta_deg, hstop) -> list:
    """One-line warnings about a table that parses but looks wrong (the fit goes on)."""
    theta = np.asarray(theta_deg, dtype=float)
    h = np.asarray(hstop, dtype=float)
    out = []
    if np.all(theta < RADIANS_SUSPECT_DEG):
        out.append(f"every angle is below {RADIANS_SUSPECT_DEG:g}° (largest "
                   f"{theta.max():.3g}°): are they in radians? --theta-col must be in degrees")
    decades = float(np.log10(h.max() / h.min()))
    if decades > MAX_DECADES:
        out.append(f"the heights span {decades:.1f} decades ({h.min():.3g} to {h.max():.3g}), "
                   f"more than {MAX_DECADES:g}: check the H_stop column and its unit")
    values, inverse, counts = np.unique(theta, return_inverse=True, return_counts=True)
    bad = []
    for k in np.flatnonzero(counts > 1):
        group = h[inverse == k]
        if group.max() / group.min() > DUPLICATE_RATIO:
            bad.append((values[k], group.min(), group.max()))
    if bad:
        th, lo, hi = bad[0]
        more = f" (and {len(bad) - 1} more angles)" if len(bad) > 1 else ""
        out.append(f"angle {th:g}° appears more than once with heights {lo:.4g} to "
                   f"{hi:.4g}, a factor over {DUPLICATE_RATIO:g}{more}: inconsistent "
                   "duplicates")
    return out
