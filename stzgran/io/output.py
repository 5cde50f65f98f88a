"""Writing results: every CSV's columns, the sidecar and atomic output (:class:`OutputSet`)."""

import contextlib
import csv
import errno
import io
import json
import math
import os
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

import stzgran
from stzgran import budget
from stzgran.parameters import file_kind
from stzgran.status import InputError, WriteError

HSTOP_COLUMNS = ("theta_deg", "hstop", "status", "method", "bracket_lo", "bracket_hi",
                 "rel_error_estimate", "evaluations", "iterations")
PROFILE_COLUMNS = ("theta_deg", "H", "y", "y_over_H", "Delta", "T", "strain_rate", "omega",
                   "u", "model", "status")
#: bench's work_precision.csv: one row per (method, variant, case).
WORK_PRECISION_COLUMNS = ("study", "method", "variant", "label", "baseline", "theta_deg", "H",
                          "N", "rtol", "options", "value", "reference", "rel_error",
                          "rel_error_estimate", "time_s", "cpu_s", "repeats", "evaluations",
                          "iterations", "status", "ok", "reference_kind", "message")
#: bench's stability.csv: one row per (point, method) of the stability map.
STABILITY_COLUMNS = ("set", "gamma", "mu", "ell", "coulomb_angle_deg", "theta_deg", "H",
                     "hstop_exact", "H_over_hstop", "method", "verdict", "exact_verdict",
                     "outcome", "status", "iterations", "value", "exact_value", "time_s",
                     "cpu_s", "naive_verdict", "naive_outcome", "message")

#: The open :func:`held` blocks' lists of finished OutputSets, innermost last.
_HELD: list = []


@contextlib.contextmanager
def held():
    """Publish the OutputSets finished in the block if it ends normally, else discard them."""
    _HELD.append([])
    try:
        yield
        budget.staging(+1)  # an interrupt waits for the end of the renames
        try:
            for out in _HELD[-1]:
                out.commit()
        finally:
            budget.staging(-1)
    finally:
        for out in _HELD.pop():
            out.discard()


class OutputSet:
    """Files staged in a hidden folder of ``out_dir``, published (atomic renames) when the block
    (or the enclosing :func:`held` block) ends normally, else discarded with any new folder."""

    def __init__(self, out_dir):
        self.out_dir = Path(out_dir)
        self._staging = None
        self._created = []
        self._staged = {}
        self.written = []  # the final paths, filled in by commit()

    def __enter__(self):
        budget.staging(+1)
        return self

    def __exit__(self, exc_type, exc, tb):
        waits = exc_type is None and bool(_HELD)
        try:
            if isinstance(exc, OSError) and self._staged:  # e.g. a full disk: the last file's
                raise write_error(exc, self.out_dir / list(self._staged)[-1]) from None
            if exc_type is None:
                budget.raise_deferred()
            if waits:
                _HELD[-1].append(self)
                self.written = [self.out_dir / name for name in self._staged]
            elif exc_type is None:
                self.commit()
        finally:
            if not waits:
                self.discard()
            budget.staging(-1)

    def _stage_path(self, name: str) -> Path:
        if self._staging is None:
            check_out_dir(self.out_dir)
            try:
                missing = [p for p in (self.out_dir, *self.out_dir.parents) if not p.exists()]
                self.out_dir.mkdir(parents=True, exist_ok=True)
                self._created = missing  # deepest first: the order to remove them
                self._staging = Path(tempfile.mkdtemp(prefix=".stzgran-staging-",
                                                      dir=self.out_dir))
            except OSError as exc:  # __exit__ removes what was created
                raise write_error(exc, self.out_dir, folder=True) from None
        self._staged[name] = self._staging / name
        return self._staged[name]

    def write_text(self, name: str, text: str) -> None:
        self._stage_path(name).write_text(text, encoding="utf-8")
        budget.raise_deferred()  # an interrupt deferred while this file was written stops here

    def write_json(self, name: str, obj) -> None:
        self.write_text(name, to_json(obj))

    def write_csv(self, name: str, frame) -> None:
        """Stage a DataFrame as CSV (no index; floats as ``repr``: they read back exactly)."""
        self.write_text(name, frame.to_csv(index=False))

    def save_figure(self, name: str, fig, dpi=120, tight=True) -> None:
        """Stage a matplotlib figure and close it (``tight``: crop to the drawn content)."""
        from matplotlib import pyplot  # loaded already: the figure was drawn with it

        try:
            fig.savefig(self._stage_path(name), dpi=dpi, bbox_inches="tight" if tight else None)
        finally:
            pyplot.close(fig)
        budget.raise_deferred()

    def commit(self) -> None:
        """Publish the staged files into ``written`` (InputError: a non-file in the way)."""
        final = [self.out_dir / name for name in self._staged]
        check_out_dir(self.out_dir, names=self._staged)
        try:
            for src, dest in zip(self._staged.values(), final):
                os.replace(src, dest)
            if final:
                self._created = []  # the folders now hold results: keep them
        except OSError as exc:
            raise write_error(exc, self.out_dir, folder=True) from None
        self.written = final

    def discard(self) -> None:
        """Remove the staged files, the staging folder and any folder this set created."""
        staging, self._staging, self._staged = self._staging, None, {}
        if staging is not None:
            shutil.rmtree(staging, ignore_errors=True)
        for folder in self._created:  # deepest first: one left in place keeps its parents
            with contextlib.suppress(OSError):
                folder.rmdir()
        self._created = []


def write_error(exc: OSError, target, folder: bool = False) -> Exception:
    """The one-line error of ``exc``, met writing ``target`` (a path, or "stdout"); in the
    ``folder`` of ``--out``, all but a full disk are the user's to fix (an InputError)."""
    if exc.errno == errno.ENOSPC:
        return WriteError(f"no space left on device writing {target}")
    if folder:
        return InputError(f"--out {str(target)!r}: cannot write there ({exc.strerror or exc}); "
                          "choose another folder")
    return WriteError(f"cannot write {target} ({exc.strerror or exc})")


def check_out_dir(path, stem=None, names=()) -> Path:
    """``path``, a writable folder or one to be, with no non-file in the way of ``names``."""
    if not str(path).strip():  # Path("") would be the current folder
        raise InputError("--out is empty; give a folder, e.g. --out results")
    path = Path(path)
    where = f"--out {str(path)!r}"
    if "\x00" in str(path):
        raise InputError(f"{where}: a path cannot contain a NUL character")
    try:
        ancestor = path
        while not ancestor.exists() and ancestor != ancestor.parent:
            if ancestor.is_symlink():
                raise InputError(f"{where}: {str(ancestor)!r} is a broken symlink; remove it")
            ancestor = ancestor.parent
        if not ancestor.is_dir():
            raise InputError(f"{where}: {str(ancestor)!r} is {file_kind(ancestor)}, not a folder; "
                             "choose another folder")
        # A probe file covers permissions, read-only and pseudo file systems, also for root.
        tempfile.TemporaryFile(prefix=".stzgran-probe-", dir=ancestor).close()
        if stem is not None:
            names = [f"{stem}{ext}" for ext in (".csv", ".png", ".json")]
        for dest in [path / name for name in names] if ancestor == path else []:
            if dest.exists() and not dest.is_file():
                raise InputError(f"{where}: {str(dest)!r} is {file_kind(dest)} in the way of "
                                 "an output; remove it or choose another folder")
    except OSError as exc:  # also a name too long, or a folder we may not even list
        raise InputError(f"{where}: cannot write in {str(ancestor)!r} ({exc.strerror or exc}); "
                         "choose a writable folder") from None
    return path


def csv_text(rows, columns) -> str:
    """CSV text of ``rows`` (dicts) under ``columns``, as pandas' ``to_csv(index=False)``."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow([("" if math.isnan(v) else repr(float(v))) if isinstance(v, float)
                         else str(v) for v in (row[c] for c in columns)])
    return buffer.getvalue()


def jsonable(obj):
    """``obj`` with numpy values as lists and numbers, paths as text, non-finite floats as words."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if hasattr(obj, "tolist"):
        return jsonable(obj.tolist())
    finite = not isinstance(obj, float) or math.isfinite(obj)
    return str(obj) if isinstance(obj, Path) or not finite else obj  # nan, inf, -inf


def to_json(obj) -> str:
    """``obj`` as indented JSON text ending in a newline (the sidecars and ``--json``)."""
    return json.dumps(jsonable(obj), indent=2, sort_keys=False) + "\n"


def sidecar(command: str, params, *, method=None, settings=None, status="ok",
            wall_time_s=None, results=None, argv=None) -> dict:
    """The metadata ``<command>.json`` holds (``argv``: the command line, default ``sys.argv``)."""
    from importlib import metadata  # the libraries' versions without importing them

    return {
        "stzgran_version": stzgran.__version__,
        "command": command,
        "command_line": list(sys.argv if argv is None else argv),
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "parameters": params.to_dict(),
        "units": ("rho*g = 1; lengths in the unit of ell (bead diameters by default); "
                  "angles in degrees"),
        "method": method,
        "settings": settings or {},
        "status": status,
        "wall_time_s": wall_time_s,
        "environment": {"python": platform.python_version(),
                        **{lib: metadata.version(lib) for lib in ("numpy", "scipy")},
                        "platform": platform.platform()},
        "results": results or {},
    }
