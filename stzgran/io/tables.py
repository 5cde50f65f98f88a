"""Users' flow/arrest outcome tables and surface-velocity tables (``fit --outcomes``,
``fit --velocity``): reading and validating the CSV files."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stzgran.errors import InputError
from stzgran.io.data import check_angles, check_positive, numeric_column, read_csv_frame

#: Default column names of an outcomes table and of a velocity table.
OUTCOME_COLUMNS = {"theta": "theta_deg", "H": "H", "outcome": "outcome"}
VELOCITY_COLUMNS = {"theta": "theta_deg", "H": "H", "u": "u_surface"}
#: Labels an outcome cell may hold (case and surrounding blanks ignored).
OUTCOME_LABELS = ("flows", "stops")


@dataclass(frozen=True)
class OutcomesTable:
    """Flow/arrest outcomes: at (θ_i, H_i) the layer flowed (``flows[i]``) or stopped.

    Attributes
    ----------
    theta_deg, H : ndarray, shape (n,)
        Angles (degrees) and heights (positive; unit of ℓ).
    flows : ndarray of bool, shape (n,)
    source, columns : str, dict
        File and the columns used (role → name).
    """

    theta_deg: np.ndarray
    H: np.ndarray
    flows: np.ndarray
    source: str
    columns: dict


@dataclass(frozen=True)
class VelocityTable:
    """Surface velocities u_i of steady layers (θ_i, H_i), model units at ρg = 1.

    Attributes
    ----------
    theta_deg, H, u : ndarray, shape (n,)
    source, columns : str, dict
    """

    theta_deg: np.ndarray
    H: np.ndarray
    u: np.ndarray
    source: str
    columns: dict


def _parse_labels(raw, col: str, where: str) -> np.ndarray:
    flows = np.empty(len(raw), dtype=bool)
    for i, cell in enumerate(raw):
        text = str(cell).strip().lower()
        if text not in OUTCOME_LABELS:
            raise InputError(f"{where}, column {col!r}, row {i + 2}: outcome {str(cell)!r} is "
                             f"not one of {', '.join(OUTCOME_LABELS)}")
        flows[i] = text == "flows"
    return flows


def load_outcomes_table(path, theta_col: str, H_col: str, outcome_col: str) -> OutcomesTable:
    """Read an outcomes CSV (header row; θ in degrees, H > 0, outcome flows/stops).

    Raises
    ------
    InputError
        Any bad file, column or cell, one line (see :func:`read_csv_frame`).
    """
    where = f"outcomes file {str(path)!r}"
    frame = read_csv_frame(Path(path), where, ((theta_col, "--theta-col"), (H_col, "--H-col"),
                                               (outcome_col, "--outcome-col")))
    theta = numeric_column(frame, theta_col, where)
    H = numeric_column(frame, H_col, where)
    check_angles(theta, where)
    check_positive(H, "H", where)
    flows = _parse_labels(frame[outcome_col].tolist(), outcome_col, where)
    return OutcomesTable(theta, H, flows, str(path),
                         {"theta": theta_col, "H": H_col, "outcome": outcome_col})


def load_velocity_table(path, theta_col: str, H_col: str, u_col: str) -> VelocityTable:
    """Read a velocity CSV (header row; θ in degrees, H > 0, surface velocity u > 0).

    Raises
    ------
    InputError
        Any bad file, column or cell (NaN, u ≤ 0, …), one line.
    """
    where = f"velocity file {str(path)!r}"
    frame = read_csv_frame(Path(path), where, ((theta_col, "--theta-col"), (H_col, "--H-col"),
                                               (u_col, "--u-col")))
    theta = numeric_column(frame, theta_col, where)
    H = numeric_column(frame, H_col, where)
    u = numeric_column(frame, u_col, where)
    check_angles(theta, where)
    check_positive(H, "H", where)
    check_positive(u, "surface velocity u", where)
    return VelocityTable(theta, H, u, str(path), {"theta": theta_col, "H": H_col, "u": u_col})
