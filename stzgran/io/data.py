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
from stzgran.io.data_checks import check_distinct_columns

#: Bundled table used by default (``hstop`` overlay, ``fit``).
DEFAULT_TABLE = "hstop_forterre_pouliquen_2003.csv"
#: Column names of the bundled tables.
DEFAULT_THETA_COLUMN = "theta_deg"
DEFAULT_HSTOP_COLUMN = "hstop_d"
#: Caption to show wherever a bundled table is plotted or reported.
BUNDLED_CAPTION = "sampled from an empirical fit law (not raw measurements)"
#: What ``--data`` expects, for its help and its error messages.
DATA_FORMAT = ("a CSV file with a header row, a column of angles θ in degrees and one column "
               "of H_stop in any length unit (it becomes the unit of ℓ), one row per angle")


@dataclass(frozen=True)
class BundledTable:
    """One of the package's H_stop tables, and where its numbers come from.

    Attributes
    ----------
    name : str
        What ``--data`` accepts, e.g. ``"pouliquen-forterre-2002"``.
    file : str
        File name in ``stzgran/data``.
    law : {"rational", "exponential"}
        Which empirical law the table was sampled from: the rational law
        L (tan θ2 − tan θ)/(tan θ − tan θ1) or the 1999 exponential law.
    provenance : str
        One line: the law, its source and parameters, how it was sampled (the full
        account is ``stzgran/data/README.md``).
    """

    name: str
    file: str
    law: str
    provenance: str


#: The bundled tables, default first. Each is *sampled from a published fit law*, for glass
#: beads of d = 0.5 mm, kept where 1.5 d ≤ H_stop ≤ 35 d (details: stzgran/data/README.md).
BUNDLED_TABLES = (
    BundledTable("forterre-pouliquen-2003", DEFAULT_TABLE, "rational",
                 "rational law L(tanθ2 − tanθ)/(tanθ − tanθ1) of Forterre & Pouliquen, "
                 "J. Fluid Mech. 486 (2003): θ1 = 20.9°, θ2 = 32.76°, L = 0.825 mm; "
                 "sampled every 0.5°"),
    BundledTable("pouliquen-forterre-2002", "hstop_pouliquen_forterre_2002.csv", "rational",
                 "rational law L(tanθ2 − tanθ)/(tanθ − tanθ1) of Pouliquen & Forterre, "
                 "J. Fluid Mech. 453 (2002), eq. 3.8: θ1 = 21.0°, θ2 = 30.7°, L = 0.65 mm; "
                 "sampled every 0.5°"),
    BundledTable("pouliquen-1999-exponential", "hstop_pouliquen_1999_exponential.csv",
                 "exponential",
                 "exponential law tanθ = tanθ1 + (tanθ2 − tanθ1) exp(−H/(A d)) of Pouliquen, "
                 "Phys. Fluids 11, 542 (1999), Table I: θ1 = 20.7°, θ2 = 32.8°, A = 1.96 "
                 "(parameters transcribed second-hand); sampled every 0.25°"),
)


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
    bundled_entry : BundledTable or None
        Which one (its name, law and provenance), when ``bundled``.
    """

    theta_deg: np.ndarray
    hstop: np.ndarray
    source: str
    theta_column: str
    hstop_column: str
    bundled: bool
    bundled_entry: BundledTable | None = None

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


def bundled_names() -> tuple:
    """Names ``--data`` accepts for the bundled tables, default first."""
    return tuple(t.name for t in BUNDLED_TABLES)


def _bundled_by_file(path: Path) -> BundledTable | None:
    """The registry entry of a file inside the package's data folder, else None."""
    folder = bundled_table_path().resolve().parent
    path = Path(path)
    if not path.is_file() or path.resolve().parent != folder:
        return None
    return next((t for t in BUNDLED_TABLES if t.file == path.name), None)


def resolve_data(source=None) -> tuple:
    """Where ``--data`` reads from: ``(path, bundled entry or None)``.

    Parameters
    ----------
    source : str or Path, optional
        A bundled table's name (:func:`bundled_names`) or a CSV path; default: the
        bundled default table. A name wins over a file of the same name in the current
        folder only when no such file exists.
    """
    if source is None:
        entry = BUNDLED_TABLES[0]
        return bundled_table_path(entry.file), entry
    text = str(source)
    path = Path(text)
    by_name = {t.name: t for t in BUNDLED_TABLES}
    if text in by_name and not path.is_file():
        entry = by_name[text]
        return bundled_table_path(entry.file), entry
    if not path.is_file():
        raise InputError(f"data file {text!r} not found; give the path of {DATA_FORMAT}, or "
                         f"a bundled table's name ({', '.join(bundled_names())}; "
                         "see stzgran fit --list-data)")
    return path, _bundled_by_file(path)


def read_csv_frame(path, where: str, columns, min_rows: int = 1):
    """Read a CSV (header row, cells as text) and check the columns it must have.

    Parameters
    ----------
    path : Path
        The file.
    where : str
        Names the file in messages, e.g. ``"data file 'x.csv'"``.
    columns : sequence of (str, str)
        Each required column and the option that names it (for the message).
    min_rows : int
        Fewest data rows accepted.

    Raises
    ------
    InputError
        Missing or unreadable file, a header naming a column twice, one column given to
        two options, a missing column or too few rows.
    """
    import csv

    import pandas as pd

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{where} not found")
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            header = [c.strip() for c in next(csv.reader(fh), [])]
        frame = pd.read_csv(path, dtype=str, skipinitialspace=True, keep_default_na=False)
    except pd.errors.EmptyDataError:
        raise InputError(f"{where} is empty; it needs a header row and data rows") from None
    except (pd.errors.ParserError, UnicodeDecodeError, OSError, csv.Error) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(f"{where} cannot be parsed as CSV: {first}") from None
    twice = sorted({c for c in header if header.count(c) > 1})
    if twice:
        raise InputError(f"{where}: its header names column {twice[0]!r} twice; give every "
                         "column its own name")
    frame.columns = [str(c).strip() for c in frame.columns]
    check_distinct_columns(**{option.lstrip("-"): col for col, option in columns})
    for col, option in columns:
        if col not in frame.columns:
            raise InputError(
                f"{where} has no column {col!r} (columns: {', '.join(frame.columns)}); "
                f"choose one with {option}"
            )
    if len(frame) < min_rows:
        raise InputError(f"{where} has {len(frame)} data rows; at least {min_rows} needed")
    return frame


def numeric_column(frame, col: str, where: str) -> np.ndarray:
    """Column ``col`` of a text frame as finite floats, shape (n,); one-line InputError
    naming the first bad cell (empty, NaN, not a number, infinite)."""
    import pandas as pd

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
    return arr


def check_angles(theta_deg, where: str) -> None:
    """Refuse angles outside (0°, 90°) (e.g. given in radians), naming the first row."""
    bad = (theta_deg <= 0) | (theta_deg >= 90)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise InputError(
            f"{where}, row {row + 2}: angle {theta_deg[row]:g}° is outside (0°, 90°); "
            "angles must be in degrees"
        )


def check_positive(values, what: str, where: str) -> None:
    """Refuse a value ≤ 0 (``what`` names the quantity), naming the first row."""
    bad = values <= 0
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise InputError(f"{where}, row {row + 2}: {what} {values[row]:g} must be positive")


def _bundled_columns(path: Path, names) -> dict | None:
    """The columns ``names`` of a bundled table as float arrays, read with the stdlib csv
    module: the package's own tables are well-formed, and reading them without pandas
    keeps ``stzgran hstop`` from loading it. None when a column is missing or a cell is
    not a finite number (the general reader then reports it)."""
    import csv

    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh, skipinitialspace=True))
    header = [c.strip() for c in rows[0]] if rows else []
    if any(name not in header or header.count(name) > 1 for name in names):
        return None
    try:
        columns = {name: np.array([float(row[header.index(name)]) for row in rows[1:]])
                   for name in names}
    except (ValueError, IndexError):
        return None
    if not all(np.all(np.isfinite(v)) for v in columns.values()):
        return None
    return columns


def load_hstop_table(path=None, theta_col: str = DEFAULT_THETA_COLUMN,
                     hstop_col: str = DEFAULT_HSTOP_COLUMN, min_rows: int = 1) -> HstopTable:
    """Read and validate an H_stop table from CSV.

    Parameters
    ----------
    path : str or Path, optional
        CSV file with a header row, or a bundled table's name (:func:`resolve_data`);
        default: the bundled Forterre & Pouliquen (2003) table.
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
    path, entry = resolve_data(path)
    where = f"data file {str(path)!r}"
    columns = _bundled_columns(path, (theta_col, hstop_col)) if entry is not None else None
    if columns is None:
        frame = read_csv_frame(path, where, ((theta_col, "--theta-col"),
                                             (hstop_col, "--hstop-col")), min_rows)
        columns = {col: numeric_column(frame, col, where) for col in (theta_col, hstop_col)}
    theta, hstop = columns[theta_col], columns[hstop_col]
    if theta.size < min_rows:
        raise InputError(f"{where} has {theta.size} data rows; at least {min_rows} needed")
    check_angles(theta, where)
    check_positive(hstop, "H_stop", where)
    return HstopTable(theta, hstop, str(path), theta_col, hstop_col, entry is not None, entry)


def mark_bundled(table: HstopTable) -> HstopTable:
    """A table read by --data from the package's own data folder is a bundled one too
    (sampled from a fit law), and must be captioned so."""
    if table.bundled:
        return table
    entry = _bundled_by_file(Path(table.source))
    return replace(table, bundled=True, bundled_entry=entry) if entry is not None else table


def as_hstop_table(table, theta_col: str | None = None,
                   hstop_col: str | None = None) -> HstopTable:
    """An :class:`HstopTable` from a table in any form a user holds one.

    Parameters
    ----------
    table : HstopTable, pandas.DataFrame, str, Path or None
        A DataFrame with the two columns, a CSV path, a bundled table's name, or None
        (the default bundled table).
    theta_col, hstop_col : str, optional
        Columns holding θ (degrees) and H_stop (default: the bundled tables' names).
    """
    theta_col = DEFAULT_THETA_COLUMN if theta_col is None else theta_col
    hstop_col = DEFAULT_HSTOP_COLUMN if hstop_col is None else hstop_col
    if isinstance(table, HstopTable):
        return table
    if hasattr(table, "columns"):  # a pandas DataFrame
        where = "the DataFrame"
        missing = [col for col in (theta_col, hstop_col) if col not in table.columns]
        if missing:
            raise InputError(f"{where} has no column {missing[0]!r}; it has "
                             f"{', '.join(map(str, table.columns))}")
        theta = numeric_column(table, theta_col, where)
        values = numeric_column(table, hstop_col, where)
        check_angles(theta, where)
        check_positive(values, "H_stop", where)
        return HstopTable(theta, values, "DataFrame", theta_col, hstop_col, False)
    return mark_bundled(load_hstop_table(table, theta_col, hstop_col))
