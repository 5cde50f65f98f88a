"""Atomic output: a command's files appear together, complete, or not at all.

A command checks its output folder before any work (:func:`check_out_dir`), then stages
every file it writes in an :class:`OutputSet`: a hidden folder inside the output folder,
renamed file by file into place by :meth:`OutputSet.commit`. If the command fails or is
interrupted before that, the staging folder is removed and the output folder is left as it
was (if the set created it, it is removed too).
"""

from __future__ import annotations

import csv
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
from stzgran.errors import InputError


class OutputSet:
    """Stage output files and publish them together.

    Use as a context manager: leaving the block normally commits, an exception (any,
    including Ctrl-C) discards. Files are staged in a hidden folder inside the output
    folder, so that publishing is one atomic rename per file on one file system; the
    staging folder, and any output folder this set created, are removed on every path
    out.

    Parameters
    ----------
    out_dir : str or Path
        Destination folder (created when the first file is staged, if missing).
    """

    def __init__(self, out_dir):
        self.out_dir = Path(out_dir)
        self._staging = None
        self._created = []
        self._staged = {}
        #: Final paths, filled in by :meth:`commit`.
        self.written = []

    def __enter__(self):
        global _STAGING
        _STAGING += 1
        return self

    def __exit__(self, exc_type, exc, tb):
        global _STAGING
        try:
            if exc_type is None:
                try:
                    _BEFORE_PUBLISH[0]()  # an interrupt deferred while staging stops here
                except BaseException:
                    self.discard()
                    raise
                self.commit()
            else:
                self.discard()
        finally:
            _STAGING -= 1
        return False

    def _stage_path(self, name: str) -> Path:
        if self._staging is None:
            check_out_dir(self.out_dir)
            try:
                self._created = _make_folders(self.out_dir)
                self._staging = Path(tempfile.mkdtemp(prefix=STAGING_PREFIX,
                                                      dir=self.out_dir))
            except OSError as exc:
                self.discard()
                raise InputError(f"--out {str(self.out_dir)!r}: cannot write there "
                                 f"({exc.strerror or exc}); choose another folder") from None
        path = self._staging / name
        self._staged[name] = path
        return path

    def _file_done(self) -> None:
        """A staged file is complete: an interrupt deferred meanwhile stops the set here."""
        _BEFORE_PUBLISH[0]()

    def write_text(self, name: str, text: str) -> None:
        self._stage_path(name).write_text(text, encoding="utf-8")
        self._file_done()

    def write_json(self, name: str, obj) -> None:
        self.write_text(name, to_json(obj))

    def write_csv(self, name: str, frame, float_format="%.10g") -> None:
        """Write a pandas DataFrame (no index)."""
        frame.to_csv(self._stage_path(name), index=False, float_format=float_format)
        self._file_done()

    def write_rows(self, name: str, rows, columns, float_format="%.10g") -> None:
        """Write rows (dicts) under a header of ``columns`` with the stdlib csv module:
        the bytes :meth:`write_csv` would write for the same table, without pandas."""
        self.write_text(name, csv_text(rows, columns, float_format))

    def save_figure(self, name: str, fig, dpi=120, tight=True) -> None:
        """Save a matplotlib figure and close it (``tight``: crop to the drawn content,
        which costs a second layout pass; a figure laid out with fixed margins skips it)."""
        # pyplot is loaded already: the figure was drawn with it (plotting.figures.agg_pyplot).
        from matplotlib import pyplot

        try:
            fig.savefig(self._stage_path(name), dpi=dpi,
                        bbox_inches="tight" if tight else None)
        finally:
            pyplot.close(fig)
        self._file_done()

    def commit(self) -> list[Path]:
        """Move every staged file into the output folder; return the final paths.

        Raises
        ------
        InputError
            If something that is not a regular file is in the way of an output (nothing
            is published then).
        """
        global _COMMITTING
        final = []
        if not self._staged:
            self.discard()
            return final
        try:
            for name in self._staged:
                dest = self.out_dir / name
                if dest.exists() and not dest.is_file():
                    raise InputError(f"--out {str(self.out_dir)!r}: {str(dest)!r} is in the "
                                     "way and is not a file; remove it or choose another "
                                     "folder")
            mode = _FILE_MODE & ~_current_umask()
            for src in self._staged.values():
                # tempfile creates 0600 files; results get the usual umask-based mode.
                os.chmod(src, mode)
            _COMMITTING = True
            for name, src in self._staged.items():
                dest = self.out_dir / name
                os.replace(src, dest)
                final.append(dest)
            self._created = []  # the folders now hold results: keep them
        except OSError as exc:
            raise InputError(f"--out {str(self.out_dir)!r}: cannot write there "
                             f"({exc.strerror or exc}); choose another folder") from None
        finally:
            _COMMITTING = False
            self.discard()
        self.written = final
        return final

    def discard(self) -> None:
        """Remove the staged files, the staging folder and any folder this set created."""
        staging, self._staging, self._staged = self._staging, None, {}
        if staging is not None:
            shutil.rmtree(staging, ignore_errors=True)
        for folder in reversed(self._created):
            try:
                folder.rmdir()
            except OSError:
                break
        self._created = []


def _cell(value, float_format: str) -> str:
    """One CSV cell as pandas' ``to_csv(float_format=...)`` writes it: floats formatted,
    NaN as an empty cell (inf stays ``inf``), integers and words as they print."""
    if isinstance(value, float):  # numpy's float64 included (a float subclass)
        return "" if math.isnan(value) else float_format % value
    return str(value)


def csv_text(rows, columns, float_format: str = "%.10g") -> str:
    """The CSV text of ``rows`` (dicts) under a header of ``columns``: the bytes pandas
    writes for the same table (no index, ``\\n`` line ends, minimal quoting)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow([_cell(row[c], float_format) for c in columns])
    return buffer.getvalue()


#: Prefix of the hidden staging folder inside the output folder.
STAGING_PREFIX = ".stzgran-staging-"
#: True while :meth:`OutputSet.commit` renames files into place (Ctrl-C then waits).
_COMMITTING = False
#: Output sets open now (files being staged: drawn, written, renamed).
_STAGING = 0
#: Called when an output set has staged a file, and when it has staged everything, before
#: it publishes: the command line installs a hook that raises the interrupt or time limit
#: that arrived meanwhile (see :func:`committing`), so the set is discarded whole. Checked
#: at every file, Ctrl-C waits for one file at most: `paper --quick` took 2.4–4.0 s to stop
#: when it waited for all its figures.
_BEFORE_PUBLISH = [lambda: None]


def committing() -> bool:
    """Whether a result set is being staged or published right now.

    An interrupt that arrives then waits (the command line defers it) until the file being
    written is complete: a signal landing inside a library that is writing a file (a PNG's
    layout, say) can leave the file half-written and its handle open, or surface as an
    unrelated error. It then takes effect at that file's end, and the set is discarded.
    """
    return _COMMITTING or _STAGING > 0


def before_publish(hook) -> None:
    """Install ``hook()``, called by every output set before it publishes its files."""
    _BEFORE_PUBLISH[0] = hook


def _make_folders(path: Path) -> list[Path]:
    """Create ``path`` and its missing parents; return those created, outermost first."""
    missing = []
    p = path
    while not p.exists() and p != p.parent:
        missing.append(p)
        p = p.parent
    missing.reverse()
    created = []
    for folder in missing:
        folder.mkdir()
        created.append(folder)
    return created


def check_out_dir(path, stem=None) -> Path:
    """Check that ``path`` can take a command's outputs, before any work is done.

    It must be a folder or creatable as one (its nearest existing ancestor a folder in
    which we can create files), writable, and not a device or other special file. With
    ``stem``, an existing ``<stem>.csv``, ``.png`` or ``.json`` inside it must be a regular
    file (a folder in the way of an output is named). Nothing is left behind.

    Raises
    ------
    InputError
        Saying what is in the way and what to do.
    """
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
                raise InputError(f"{where}: {str(ancestor)!r} is a broken symbolic link; "
                                 "remove it or choose another folder")
            ancestor = ancestor.parent
        if not ancestor.is_dir():
            kind = _kind(ancestor)
            if ancestor == path:
                raise InputError(f"{where} is {kind}, not a folder; choose a folder")
            raise InputError(f"{where}: {str(ancestor)!r} is {kind}, not a folder, so the "
                             "output folder cannot be created there; choose another")
        _probe_writable(ancestor, where, path)
        if stem is not None and ancestor == path:
            for ext in (".csv", ".png", ".json"):
                dest = path / f"{stem}{ext}"
                if dest.exists() and not dest.is_file():
                    raise InputError(f"{where}: {str(dest)!r} is {_kind(dest)} in the way of "
                                     "an output; remove it or choose another folder")
    except OSError as exc:  # e.g. a name too long, or a folder we may not even list
        raise InputError(f"{where}: unusable ({exc.strerror or exc}); choose another "
                         "folder") from None
    return path


def _kind(path: Path) -> str:
    import stat

    mode = path.stat().st_mode
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISFIFO(mode) or stat.S_ISSOCK(mode):
        return "a pipe or socket"
    return "a file"


def _probe_writable(folder: Path, where: str, target: Path) -> None:
    """Create and remove a probe file in ``folder``: the one test that covers permissions,
    read-only file systems and pseudo file systems (/proc, /sys) alike, also for root."""
    try:
        fd, probe = tempfile.mkstemp(prefix=".stzgran-probe-", dir=folder)
    except OSError as exc:
        verb = "write in" if folder == target else "create a folder in"
        raise InputError(f"{where}: cannot {verb} {str(folder)!r} ({exc.strerror or exc}); "
                         "choose a writable folder") from None
    os.close(fd)
    os.unlink(probe)


#: Mode of result files before the umask (rw for everyone, like open() would give).
_FILE_MODE = 0o666


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def to_json(obj) -> str:
    """``obj`` as indented JSON text ending in a newline, made JSON-safe by
    :func:`jsonable`: the one format of the sidecars and of ``--json`` on stdout."""
    return json.dumps(jsonable(obj), indent=2, sort_keys=False) + "\n"


def jsonable(obj):
    """Convert numpy scalars/arrays and non-finite floats to JSON-safe values.

    Non-finite floats become the strings "inf", "-inf" and "nan" (JSON has no such
    numbers, and ``json.dumps`` would write invalid JSON otherwise).
    """
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if hasattr(obj, "tolist"):
        return jsonable(obj.tolist())
    if isinstance(obj, float):
        if math.isnan(obj):
            return "nan"
        if math.isinf(obj):
            return "inf" if obj > 0 else "-inf"
        return obj
    if isinstance(obj, Path):
        return str(obj)
    return obj


def library_version(name: str) -> str:
    """The version of the library ``name``, without importing it: a command that does not
    need scipy (``stzgran hstop``) must not load it just to record its version."""
    module = sys.modules.get(name)
    if module is not None:
        return module.__version__
    from importlib import metadata

    return metadata.version(name)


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
            "numpy": library_version("numpy"),
            "scipy": library_version("scipy"),
            "platform": platform.platform(),
        },
        "results": results or {},
    }
