"""Reading the CSV tables a user fits (H_stop(θ), outcomes, velocities); ``#`` lines skipped."""

import csv
from collections import namedtuple
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from stzgran.parameters import USABLE_RANGE, read_input_file
from stzgran.status import InputError

#: Bundled table used by default (``hstop`` overlay, ``fit``), and its column names.
DEFAULT_TABLE = "hstop_forterre_pouliquen_2003.csv"
DEFAULT_THETA_COLUMN = "theta_deg"
DEFAULT_HSTOP_COLUMN = "hstop_d"
#: Caption wherever a bundled table is plotted or reported.
BUNDLED_CAPTION = "sampled from an empirical fit law (not raw measurements)"
#: The labels an outcome cell may hold (case and surrounding blanks ignored).
OUTCOME_LABELS = ("flows", "stops")
#: Largest data file ``fit`` reads (bytes) and most rows it fits (its leave-one-out refits).
MAX_TABLE_BYTES = 1_000_000
MAX_TABLE_ROWS = 20_000
#: A bundled H_stop table: ``--data`` name, file in ``stzgran/data``, one-line provenance.
BundledTable = namedtuple("BundledTable", ("name", "file", "provenance"))
#: The bundled tables, default first: glass beads of d = 0.5 mm, 1.5 d ≤ H_stop ≤ 35 d.
BUNDLED_TABLES = (
    BundledTable("forterre-pouliquen-2003", DEFAULT_TABLE,
                 "rational law L(tanθ2 − tanθ)/(tanθ − tanθ1) of Forterre & Pouliquen, "
                 "J. Fluid Mech. 486 (2003): θ1 = 20.9°, θ2 = 32.76°, L = 0.825 mm; "
                 "sampled every 0.5°"),
    BundledTable("pouliquen-forterre-2002", "hstop_pouliquen_forterre_2002.csv",
                 "rational law L(tanθ2 − tanθ)/(tanθ − tanθ1) of Pouliquen & Forterre, "
                 "J. Fluid Mech. 453 (2002), eq. 3.8: θ1 = 21.0°, θ2 = 30.7°, L = 0.65 mm; "
                 "sampled every 0.5°"),
    BundledTable("pouliquen-1999-exponential", "hstop_pouliquen_1999_exponential.csv",
                 "exponential law tanθ = tanθ1 + (tanθ2 − tanθ1) exp(−H/(A d)) of Pouliquen, "
                 "Phys. Fluids 11, 542 (1999), Table I: θ1 = 20.7°, θ2 = 32.8°, A = 1.96 "
                 "(parameters transcribed second-hand); sampled every 0.25°"),
)


@dataclass(frozen=True)
class HstopTable:
    """H_stop(θ) of ``source``: ``theta_deg`` in (0°, 90°) and ``hstop`` > 0, shape (n,)."""

    theta_deg: np.ndarray
    hstop: np.ndarray
    source: str
    theta_column: str
    hstop_column: str
    bundled_entry: BundledTable | None = None

    @property
    def bundled(self) -> bool:  # one of the package's tables (sampled from a fit law)
        return self.bundled_entry is not None

    @property
    def label(self) -> str:  # the file's name, captioned when it is a bundled table
        name = Path(self.source).name
        return f"{name} ({BUNDLED_CAPTION})" if self.bundled else name


#: Flow/arrest outcomes ``flows`` at (θ in degrees, H), shape (n,); ``columns``: role → col.
OutcomesTable = namedtuple("OutcomesTable", ("theta_deg", "H", "flows", "source", "columns"))
#: Surface velocities ``u`` (ρg = 1) at (θ in degrees, H), shape (n,); ``columns``: by role.
VelocityTable = namedtuple("VelocityTable", ("theta_deg", "H", "u", "source", "columns"))


def read_columns(path, kind: str, roles: dict, min_rows: int = 1) -> tuple[str, dict, list]:
    """``(where, cells, lines)``: the file's name, the cells of ``roles``' columns, line numbers."""
    where = f"{kind} file {str(path)!r}"
    raw = read_input_file(path, where, MAX_TABLE_BYTES)
    try:
        text = raw.decode("utf-8-sig")
        numbered = [(k, line) for k, line in enumerate(text.splitlines(), 1)
                    if line.strip() and not line.lstrip().startswith("#")]
        rows = list(csv.reader([line for _, line in numbered], skipinitialspace=True))
    except (UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"{where} cannot be parsed as CSV: {exc}") from None
    if not rows:
        raise InputError(f"{where} is empty; it needs a header row and data rows")
    header = [c.strip() for c in rows[0]]
    twice = sorted({c for c in header if header.count(c) > 1})
    if twice:
        raise InputError(f"{where}: its header names column {twice[0]!r} twice; rename one")
    check_distinct_columns(**{f"{role}-col": col for role, col in roles.items()})
    for role, col in roles.items():
        if col not in header:
            raise InputError(f"{where} has no column {col!r} (columns: {', '.join(header)}); "
                             f"choose one with --{role}-col")
    for (line, _), row in zip(numbered[1:], rows[1:]):
        if len(row) > len(header):
            raise InputError(f"{where} cannot be parsed as CSV: line {line} has {len(row)} "
                             f"cells, the header {len(header)}")
    if len(rows) - 1 < min_rows:
        raise InputError(f"{where} has {len(rows) - 1} data rows; at least {min_rows} needed")
    cells = {col: [row[header.index(col)].strip() if header.index(col) < len(row) else ""
                   for row in rows[1:]] for col in roles.values()}
    return where, cells, [line for line, _ in numbered[1:]]


def numeric_column(cells, col: str, where: str, lines=None, *, angles: bool = False,
                   positive: str | None = None) -> np.ndarray:
    """Cells as finite floats, shape (n,) (``angles``: in (0°, 90°); ``positive``: > 0, named)."""
    values = np.empty(len(cells))
    for i, cell in enumerate(cells):
        at = f"{where}, column {col!r}, row {lines[i] if lines else i + 2}"
        try:
            if isinstance(cell, bool):  # float(True) is 1.0, but a bool is no number
                raise TypeError(cell)
            values[i] = float(cell)
            if not np.isfinite(values[i]):
                raise ValueError(cell)
        except (TypeError, ValueError):
            text = str(cell).strip()
            what = f"{text!r} is not a finite number" if text else "is empty"
            raise InputError(f"{at}: {what}; every cell must hold a finite number") from None
        if angles and not 0 < values[i] < 90:
            raise InputError(f"{at}: angle {values[i]:g}° is outside (0°, 90°); give degrees")
        if positive and not USABLE_RANGE[0] <= values[i] <= USABLE_RANGE[1]:
            raise InputError(f"{at}: {positive} {values[i]:g} must be positive, within "
                             f"{USABLE_RANGE[0]:g} … {USABLE_RANGE[1]:g}")
    return values


def check_distinct_columns(**columns) -> None:
    """Refuse a column named for two roles (keywords: options without dashes; None: not given)."""
    seen = {}
    for option, name in columns.items():
        if name is not None and name in seen:
            raise InputError(f"column {name!r} is named by both --{seen[name]} and "
                             f"--{option}; each role needs its own column")
        seen[name] = option


def bundled_table_path(name: str = DEFAULT_TABLE) -> Path:
    return Path(str(resources.files("stzgran") / "data" / name))


def load_hstop_table(source=None, theta_col: str = DEFAULT_THETA_COLUMN,
                     hstop_col: str = DEFAULT_HSTOP_COLUMN, min_rows: int = 1) -> HstopTable:
    """Read the H_stop table ``source``: a bundled name, a CSV path or None (the default table)."""
    by_name = {t.name: t for t in BUNDLED_TABLES}
    if source is None or (str(source) in by_name and not Path(str(source)).is_file()):
        entry = BUNDLED_TABLES[0] if source is None else by_name[str(source)]
        path = bundled_table_path(entry.file)
    else:
        path = Path(str(source))
        if not path.exists() or not str(source).strip():  # Path("") is the current folder
            raise InputError(f"data file {str(source)!r} not found; give a CSV file with a "
                             "header row, a column of θ in degrees and one of H_stop, or a "
                             f"bundled table's name ({', '.join(by_name)}; see stzgran fit "
                             "--list-data)")
        inside = path.resolve().parent == bundled_table_path().resolve().parent
        entry = next((t for t in BUNDLED_TABLES if inside and t.file == path.name), None)
    where, cells, lines = read_columns(path, "data", {"theta": theta_col, "hstop": hstop_col},
                                       min_rows)
    theta = numeric_column(cells[theta_col], theta_col, where, lines, angles=True)
    hstop = numeric_column(cells[hstop_col], hstop_col, where, lines, positive="H_stop")
    return HstopTable(theta, hstop, str(path), theta_col, hstop_col, entry)


def as_hstop_table(table, theta_col: str | None = None,
                   hstop_col: str | None = None) -> HstopTable:
    """An :class:`HstopTable` from itself, a DataFrame, a path, a bundled name or None."""
    theta_col = DEFAULT_THETA_COLUMN if theta_col is None else theta_col
    hstop_col = DEFAULT_HSTOP_COLUMN if hstop_col is None else hstop_col
    if table is None or isinstance(table, (str, Path)):  # a path, a name or None
        return load_hstop_table(table, theta_col, hstop_col)
    if not hasattr(table, "columns"):
        raise InputError(f"a table must be a DataFrame, a CSV path or a bundled table's name, "
                         f"got {type(table).__name__}")
    missing = [col for col in (theta_col, hstop_col) if col not in table.columns]
    if missing:
        raise InputError(f"the DataFrame has no column {missing[0]!r}; it has "
                         f"{', '.join(map(str, table.columns))}")
    return columns_table(table[theta_col].tolist(), table[hstop_col].tolist(), "the DataFrame",
                         "DataFrame", theta_col, hstop_col)


def columns_table(theta, hstop, where: str, source: str, theta_col: str,
                  hstop_col: str) -> HstopTable:
    """An :class:`HstopTable` of two lists, each value checked as a CSV cell is."""
    if len(theta) != len(hstop):
        raise InputError(f"{where}: {theta_col} has {len(theta)} values, {hstop_col} "
                         f"{len(hstop)}; give one H_stop per angle")
    return HstopTable(numeric_column(theta, theta_col, where, angles=True),
                      numeric_column(hstop, hstop_col, where, positive="H_stop"),
                      source, theta_col, hstop_col)


def check_rows(n: int, source) -> None:
    if n > MAX_TABLE_ROWS:
        raise InputError(f"data file {str(source)!r} has {n} rows; stzgran fit fits at "
                         f"most {MAX_TABLE_ROWS}: thin or bin the table first")


def load_sigma(path, column: str, n: int) -> np.ndarray:
    """Absolute uncertainties of H_stop (its unit) from ``column`` of a CSV, shape (n,)."""
    where, cells, lines = read_columns(path, "data", {"sigma": column})
    values = numeric_column(cells[column], column, where, lines, positive="σ")
    if values.size != n:
        raise InputError(f"{where}: column {column!r} has {values.size} rows, not {n}")
    return values


def sanity_warnings(theta_deg, hstop) -> list:
    """One-line warnings about a table that parses but looks wrong (the fit goes on)."""
    theta, h = np.asarray(theta_deg, dtype=float), np.asarray(hstop, dtype=float)
    out = []  # 1 rad = 57°; measured tables span 1–2 decades, replicates scatter 10–20 %
    if np.all(theta < 1.0):
        out.append(f"every angle is below 1° (largest {theta.max():.3g}°): are they in "
                   "radians? --theta-col must be in degrees")
    decades = float(np.log10(h.max() / h.min()))
    if decades > 6.0:
        out.append(f"the heights span {decades:.1f} decades ({h.min():.3g} to {h.max():.3g}), "
                   "more than 6: check the H_stop column and its unit")
    spans = [(t, h[theta == t].min(), h[theta == t].max()) for t in np.unique(theta)]
    bad = [(t, lo, hi) for t, lo, hi in spans if hi / lo > 2.0]
    if bad:
        th, lo, hi = bad[0]
        more = f" (and {len(bad) - 1} more angles)" if len(bad) > 1 else ""
        out.append(f"angle {th:g}° appears more than once with heights {lo:.4g} to "
                   f"{hi:.4g}, a factor over 2{more}: inconsistent duplicates")
    return out


def _points(path, kind: str, theta_col: str, H_col: str, role: str, col: str) -> tuple:
    # (where, the cells of col, line numbers, θ in degrees, H > 0, the columns by role)
    roles = {"theta": theta_col, "H": H_col, role: col}
    where, cells, lines = read_columns(path, kind, roles)
    theta = numeric_column(cells[theta_col], theta_col, where, lines, angles=True)
    H = numeric_column(cells[H_col], H_col, where, lines, positive="H")
    return where, cells[col], lines, theta, H, roles


def load_outcomes_table(path, theta_col: str, H_col: str, outcome_col: str) -> OutcomesTable:
    """Read an outcomes CSV (θ in degrees, H > 0, outcome flows/stops)."""
    where, cells, lines, theta, H, roles = _points(path, "outcomes", theta_col, H_col,
                                                   "outcome", outcome_col)
    labels = [cell.lower() for cell in cells]
    for i, label in enumerate(labels):
        if label not in OUTCOME_LABELS:
            raise InputError(f"{where}, column {outcome_col!r}, row {lines[i]}: outcome "
                             f"{cells[i]!r} is not one of {', '.join(OUTCOME_LABELS)}")
    return OutcomesTable(theta, H, np.array(labels) == "flows", str(path), roles)


def load_velocity_table(path, theta_col: str, H_col: str, u_col: str) -> VelocityTable:
    """Read a velocity CSV (θ in degrees, H > 0, surface velocity u > 0)."""
    where, cells, lines, theta, H, roles = _points(path, "velocity", theta_col, H_col, "u", u_col)
    u = numeric_column(cells, u_col, where, lines, positive="surface velocity u")
    return VelocityTable(theta, H, u, str(path), roles)
