"""Atomic output: a command's files appear together, complete, or not at all.

A command stages every file it writes in an :class:`OutputSet`; nothing is visible in the
output folder until :meth:`OutputSet.commit`, which renames each temporary file into
place. If the command fails before that, the temporary files are removed and the folder
is left as it was (it is not even created).
"""

from __future__ import annotations

import json
import math
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import stzgran


class OutputSet:
    """Stage output files and publish them together.

    Use as a context manager: leaving the block normally commits, an exception discards.

    Parameters
    ----------
    out_dir : str or Path
        Destination folder (created at commit if missing).
    """

    def __init__(self, out_dir):
        self.out_dir = Path(out_dir)
        self._staging = None
        self._staged = {}
        #: Final paths, filled in by :meth:`commit`.
        self.written = []

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.commit()
        else:
            self.discard()
        return False

    def _stage_path(self, name: str) -> Path:
        if self._staging is None:
            self._staging = Path(tempfile.mkdtemp(prefix=".stzgran-staging-"))
        path = self._staging / name
        self._staged[name] = path
        return path

    def write_text(self, name: str, text: str) -> None:
        self._stage_path(name).write_text(text, encoding="utf-8")

    def write_json(self, name: str, obj) -> None:
        self.write_text(name, json.dumps(_jsonable(obj), indent=2, sort_keys=False) + "\n")

    def write_csv(self, name: str, frame, float_format="%.10g") -> None:
        """Write a pandas DataFrame (no index)."""
        frame.to_csv(self._stage_path(name), index=False, float_format=float_format)

    def save_figure(self, name: str, fig, dpi=120, tight=True) -> None:
        """Save a matplotlib figure and close it (``tight``: crop to the drawn content,
        which costs a second layout pass; a figure laid out with fixed margins skips it)."""
        from stzgran.io.figures import agg_pyplot

        fig.savefig(self._stage_path(name), dpi=dpi, bbox_inches="tight" if tight else None)
        agg_pyplot().close(fig)

    def commit(self) -> list[Path]:
        """Move every staged file into the output folder; return the final paths."""
        final = []
        if not self._staged:
            return final
        self.out_dir.mkdir(parents=True, exist_ok=True)
        try:
            for name, src in self._staged.items():
                dest = self.out_dir / name
                # Copy into the destination folder first, then rename: os.replace is
                # atomic only within one file system, and the staging folder may not be.
                fd, tmp = tempfile.mkstemp(prefix=f".{name}.", dir=self.out_dir)
                with os.fdopen(fd, "wb") as out, open(src, "rb") as inp:
                    out.write(inp.read())
                # mkstemp creates 0600 files; results get the usual umask-based mode.
                os.chmod(tmp, _FILE_MODE & ~_current_umask())
                os.replace(tmp, dest)
                final.append(dest)
        finally:
            self.discard()
        self.written = final
        return final

    def discard(self) -> None:
        """Remove the staged files."""
        if self._staging is not None:
            for path in self._staging.iterdir():
                path.unlink()
            self._staging.rmdir()
            self._staging = None
        self._staged = {}


#: Mode of result files before the umask (rw for everyone, like open() would give).
_FILE_MODE = 0o666


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _jsonable(obj):
    """Convert numpy scalars/arrays and non-finite floats to JSON-safe values.

    Non-finite floats become the strings "inf", "-inf" and "nan" (JSON has no such
    numbers, and ``json.dumps`` would write invalid JSON otherwise).
    """
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if hasattr(obj, "tolist"):
        return _jsonable(obj.tolist())
    if isinstance(obj, float):
        if math.isnan(obj):
            return "nan"
        if math.isinf(obj):
            return "inf" if obj > 0 else "-inf"
        return obj
    if isinstance(obj, Path):
        return str(obj)
    return obj


def sidecar(command: str, params, *, method=None, settings=None, status="ok",
            wall_time_s=None, results=None, argv=None) -> dict:
    """The metadata every command writes next to its results (``<command>.json``).

    Parameters
    ----------
    command : str
        Subcommand name.
    params : STZParameters
        The full parameter set used.
    method : str, optional
        Numerical method (or "closed-form").
    settings : dict, optional
        Method settings (grid, tolerances, …).
    status : str
        Overall status of the run.
    wall_time_s : float, optional
        Wall time of the computation.
    results : dict, optional
        Command-specific results.
    argv : list of str, optional
        Command line (default: ``sys.argv``).
    """
    import numpy
    import scipy

    return {
        "stzgran_version": stzgran.__version__,
        "command": command,
        "command_line": list(sys.argv if argv is None else argv),
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "parameters": params.to_dict(),
        "units": "rho*g = 1; lengths in the unit of ell (bead diameters by default); angles in degrees",
        "method": method,
        "settings": settings or {},
        "status": status,
        "wall_time_s": wall_time_s,
        "environment": {
            "python": platform.python_version(),
            "numpy": numpy.__version__,
            "scipy": scipy.__version__,
            "platform": platform.platform(),
        },
        "results": results or {},
    }
