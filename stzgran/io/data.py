"""Reference H_stop(θ) tables: the bundled glass-bead tables and users' own CSV files.

The bundled tables are *sampled from empirical fit laws* of Pouliquen and co-workers, not
raw measurements (see ``stzgran/data/README.md``, also at the top-level ``data/``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

import numpy as np

from stzgran.errors import InputError

#: Bundled table used by default (``hstop`` overlay, ``fit``).
DEFAULT_TABLE = "hstop_forterre_pouliquen_2003.csv"
#: Column names of the bundled tables.
DEFAULT_THETA_COLUMN = "theta_deg"
DEFAULT_HSTOP_COLUMN = "hstop_d"
#: Caption to show wherever a bundled table is plotted or reported.
BUNDLED_CAPTION = "sampled from an empirical fit law (not raw measurements)"


@dataclass(frozen=True)
class HstopTable:
    """An H_stop(θ) table.

    Attributes
    ----------
    theta_deg : ndarray, shape (n,)
        Angles (degrees), in (0°, 90°).
    hstop : ndarray, shape (n,)
        H_stop, positive, in the unit of the column (bead diameters for ``hstop_d``).
    source : str
        File the table came from.
    theta_column, hstop_column : str
        Columns used.
    bundled : bool
        Whether it is one of the package's tables (sampled from a fit law).
    """

    theta_deg: np.ndarray
    hstop: np.ndarray
    source: str
    theta_column: str
    hstop_column: str
    bundled: bool

    @property
    def label(self) -> str:
        name = Path(self.source).name
        return f"{name} ({BUNDLED_CAPTION})" if self.bundled else name


def bundled_table_path(name: str = DEFAULT_TABLE) -> Path:
    """Path of a bundled table inside the installed package."""
    path = Path(str(resources.files("stzgran") / "data" / name))
    if not path.is_file():
        raise InputError(f"bundled table {name!r} not found in the installed package")
    return path


def load_hstop_table(path=None, theta_col: str = DEFAULT_THETA_COLUMN,
                     hstop_col: str = DEFAULT_HSTOP_COLUMN, min_rows: int = 1) -> HstopTable:
    """Read and validate an H_stop table from CSV.

    Parameters
    ----------
    path : str or Path, optional
        CSV file with a header row; default: the bundled Forterre & Pouliquen (2003) table.
    theta_col, hstop_col : str
        Columns holding θ (degrees) and H_stop.
    min_rows : int
        Fewest rows accepted (e.g. the number of free parameters of a fit).

    Raises
    ------
    InputError
        Missing file, missing column, non-numeric, NaN or infinite cells, too few rows,
        angles outside (0°, 90°) or non-positive H_stop — each with a one-line message.
    """
    import pandas as pd

    bundled = path is None
    path = bundled_table_path() if bundled else Path(path)
    where = f"data file {str(path)!r}"
    if not path.is_file():
        raise InputError(f"{where} not found")
    try:
        frame = pd.read_csv(path, dtype=str, skipinitialspace=True, keep_default_na=False)
    except pd.errors.EmptyDataError:
        raise InputError(f"{where} is empty; it needs a header row and data rows") from None
    except (pd.errors.ParserError, UnicodeDecodeError, OSError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(f"{where} cannot be parsed as CSV: {first}") from None
    frame.columns = [str(c).strip() for c in frame.columns]
    for col, option in ((theta_col, "--theta-col"), (hstop_col, "--hstop-col")):
        if col not in frame.columns:
            raise InputError(
                f"{where} has no column {col!r} (columns: {', '.join(frame.columns)}); "
                f"choose one with {option}"
            )
    if len(frame) < min_rows:
        raise InputError(f"{where} has {len(frame)} data rows; at least {min_rows} needed")
    columns = {}
    for col in (theta_col, hstop_col):
        raw = frame[col]
        values = pd.to_numeric(raw, errors="coerce")
        bad = values.isna()
        if bad.any():
            row = int(np.flatnonzero(bad.to_numpy())[0])
            cell = raw.iloc[row]
            if not isinstance(cell, str) or not cell.strip():
                what = "is empty"
            elif cell.strip().lower() == "nan":
                what = "is NaN"
            else:
                what = f"{cell!r} is not a number"
            raise InputError(f"{where}, column {col!r}, row {row + 2}: {what}; every cell "
                             "must hold a finite number")
        arr = values.to_numpy(dtype=float)
        if not np.all(np.isfinite(arr)):
            row = int(np.flatnonzero(~np.isfinite(arr))[0])
            raise InputError(f"{where}, column {col!r}, row {row + 2}: value is not finite")
        columns[col] = arr
    theta, hstop = columns[theta_col], columns[hstop_col]
    bad = (theta <= 0) | (theta >= 90)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise InputError(
            f"{where}, row {row + 2}: angle {theta[row]:g}° is outside (0°, 90°); "
            "angles must be in degrees"
        )
    bad = hstop <= 0
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise InputError(f"{where}, row {row + 2}: H_stop {hstop[row]:g} must be positive")
    return HstopTable(theta, hstop, str(path), theta_col, hstop_col, bundled)


def mark_bundled(table: HstopTable) -> HstopTable:
    """A table read by --data from the package's own data folder is a bundled one too
    (sampled from a fit law), and must be captioned so."""
    if table.bundled:
        return table
    folder = bundled_table_path().resolve().parent
    if Path(table.source).resolve().parent == folder:
        return replace(table, bundled=True)
    return table
