"""Run the CLI on bad and edge inputs and count what breaks the bad-input contract.

Each case runs ``python -m stzgran ...`` in a fresh working folder with its own TMPDIR and
a wall-clock limit, and is checked for:

- traceback: ``Traceback`` on stderr;
- internal-error: the CLI's last-resort one line for an unexpected exception (a bug);
- warning: raw numpy/Python warning text on stderr (``RuntimeWarning``, ``overflow
  encountered`` ...);
- leak: a file left in the case's TMPDIR, a hidden temporary file in the output folder, or
  (exit status 2) any file in the output folder;
- hang: no answer within ``--timeout`` seconds (default 45);
- not-one-line: exit status 2 with more than one line on stderr;
- bad-exit: an exit status outside {0, 1, 2} (128 + n only for a stop signal n; for a
  closed stdout 0 or 141 and nothing on stderr; for a full disk or stdout 1 and one line
  ``no space left on device writing …``);
- misleading: a case-specific check on the message (e.g. it must not blame N when H is
  the cause) or on the exit status (an input that must be refused).

Kinds: options across the double range; config and data files (special files, encodings,
BOMs, sizes, overflowing numbers, degenerate tables); the environment (MPLBACKEND,
PYTHONIOENCODING, MPLCONFIGDIR); stop signals (SIGINT, SIGTERM, SIGHUP); a full disk (a small
tmpfs when this user may mount one, else skipped and said so) and a full stdout
(/dev/full); closed stdout pipes; API misuse (``python -c``).

Prints one line per case that breaks something, then the counts.

    python benchmarks/bad_inputs.py                  # this checkout
    PYTHONPATH=/some/other/checkout python benchmarks/bad_inputs.py   # another one
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: The checkout whose stzgran is run (unless PYTHONPATH names another one).
ROOT = Path(__file__).resolve().parents[1]
#: --round-two: run only issue 24's kinds.
ROUND_TWO_ONLY = False
WARNING_TEXT = re.compile(r"RuntimeWarning|UserWarning|DeprecationWarning|overflow encountered|"
                          r"invalid value encountered|divide by zero encountered|"
                          r"warnings\.warn")


def _cases():
    """(label, argv, setup, check) tuples; setup(folder) prepares files, check(rc, err)
    returns a complaint or None."""
    big = "1e308"
    tiny = "1e-300"
    cases = []

    def add(args, setup=None, check=None, label=None, timeout=None, **how):
        cases.append((label or " ".join(args), list(args), setup, check, timeout, how))

    def refused(rc, err):
        return None if rc == 2 else f"exit {rc}, expected 2 (refused)"

    def not_blaming(*words):
        def check(rc, err):
            for w in words:
                if w in err:
                    return f"message names {w!r}"
            return None
        return check

    def make_file(name):
        def setup(folder):
            (folder / name).write_text("x")
        return setup

    def make_dir_in_way(folder):
        (folder / "D" / "hstop.csv").mkdir(parents=True)

    def make_readonly(folder):
        # root ignores permission bits: a read-only tmpfs is then the real test (if the
        # machine lets us mount one; else the chmod'd folder only tests non-root users).
        ro = folder / "RO"
        ro.mkdir()
        if os.geteuid() == 0:
            subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(ro)],
                           capture_output=True)
        if not os.path.ismount(ro):
            ro.chmod(0o555)

    # --- the reproduced tracebacks -----------------------------------------------------
    add(["profile", "--theta", "89.99", "--H", "5"])
    add(["fit", "--bounds", "gamma=1e308:inf"])
    add(["evolve", "--N", "100000000"])
    add(["evolve", "--n-out", "100000000"])
    add(["evolve", "--mu", tiny])
    add(["evolve", "--gamma", big])
    add(["evolve", "--eps0", tiny])
    add(["hstop", "--out", "/dev/null"])
    add(["paper", "--quick", "--out", "/dev/null"])
    add(["hstop", "--out", "FILE/sub"], setup=make_file("FILE"))
    add(["hstop", "--out", "/proc/x"])
    add(["shear", "--theta", "24", "--out", "/sys/x"])
    add(["hstop", "--out", "RO"], setup=make_readonly)
    add(["fit", "--out", "RO/sub"], setup=make_readonly)
    add(["hstop", "--out", "D"], setup=make_dir_in_way)
    add(["hstop", "--theta-range", "18:32:1e-320"])
    add(["hstop", "--N", "100000000", "--method", "linear", "--theta", "24"])
    add(["hstop", "--gamma", big, "--method", "linear", "--theta", "24"])
    # --- hangs -------------------------------------------------------------------------
    add(["evolve", "--t-end", big])
    add(["paper", "--gamma", big])
    add(["evolve", "--lambda-init", "0"], timeout=180)  # ~1 min of honest work
    add(["evolve", "--lambda-init", "0", "--max-seconds", "10"])
    # --- misleading messages -----------------------------------------------------------
    add(["profile", "--H", tiny], check=not_blaming("N = ", "smaller N"))
    add(["profile", "--ell", tiny, "--H", "5"], check=not_blaming("N = ", "smaller N"))
    add(["profile", "--ell", "1e300", "--H", "5"], check=not_blaming("N = ", "smaller N"))
    add(["paper", "--quick", "--ell", tiny], check=not_blaming("N = ", "smaller N"))
    add(["bench", "--quick", "--mu", tiny], check=not_blaming("90.2", "angle 9"))
    add(["hstop", "--theta-range", ""], check=refused)
    add(["profile", "--mu", "400"], check=lambda rc, err: None if rc in (0, 2) else
        f"exit {rc}: μ tan θ = 178 is inside the rate limit, must be computed or refused")
    add(["profile", "--gamma", big])
    # --- click's own usage errors (one line) -------------------------------------------
    add(["shear", "--gamma", "0"], check=refused)
    add(["profile", "--N", "3.5"], check=refused)
    add(["profile", "--model", "foo"], check=refused)
    add(["shear", "--config", "."], check=refused)
    add(["fit", "--data", "."], check=refused)
    add(["shear", "--out", "FILE"], setup=make_file("FILE"), check=refused)
    add(["shear", "--nope"], check=refused)
    add(["nope"], check=refused)
    add(["profile", "--H", "５"])
    # --- more: parameters across the double range --------------------------------------
    for name in ("gamma", "mu", "ell", "E0", "alpha", "eps0"):
        for value in (tiny, big, "nan", "inf", "-1", ""):
            add(["shear", "--theta", "24", f"--{name}", value])
    for name in ("gamma", "mu", "E0", "alpha"):
        for value in (tiny, big):
            add(["profile", "--H", "5", f"--{name}", value])
            add(["hstop", "--theta", "24", f"--{name}", value])
    for value in ("0", "90", "89.99999", "1e-300", "nan", "-inf", "1e308", ""):
        add(["shear", "--theta", value])
        add(["profile", "--theta", value, "--H", "5"])
        add(["hstop", "--theta", value])
    for value in ("0", "nan", "inf", "1e300", "-5", "5,,6", "5," * 5000 + "5"):
        add(["profile", "--H", value],
            label="profile --H " + (value if len(value) < 30 else "<5 x 5001>"))
    for value in ("1", "-3", "1e9", "10"):
        add(["profile", "--N", value])
    for value in ("0", "nan", "-1", "1e308"):
        add(["profile", "--tol", value])
    for value in ("18:32", "32:18:0.5", "18:32:0", "18:32:-1", "18:32:nan", "0:90:1",
                  "18:32:1e-9", "a:b:c", "18:inf:1"):
        add(["hstop", "--theta-range", value])
    for value in ("0", "nan", "1", "1e-300"):
        add(["hstop", "--theta", "24", "--rtol", value])
    for value in ("1", "1e9", "-4"):
        add(["hstop", "--theta", "24", "--method", "nonlinear", "--N", value])
    add(["hstop", "--theta", "24", "--method", "dynamic", "--t-end", tiny])
    add(["hstop", "--theta", "24", "--method", "dynamic", "--t-end", "1e308"])
    add(["hstop", "--theta", "24", "--data", "missing.csv"])
    add(["hstop", "--theta", "24", "--data", "E.csv"], setup=make_file("E.csv"))
    for option, value in (("--H", tiny), ("--H", big), ("--H", "nan"), ("--t-end", tiny),
                          ("--t-end", "nan"), ("--n-out", "1"), ("--n-out", "-5"),
                          ("--N", "1"), ("--N", "0"), ("--rtol", "0"), ("--rtol", "1"),
                          ("--lambda-init", "-1"), ("--lambda-init", big),
                          ("--perturbation", big), ("--H-init", tiny), ("--H-init", big),
                          ("--theta-init", "90"), ("--alpha", tiny), ("--alpha", big),
                          ("--E0", big), ("--E0", tiny), ("--ell", tiny), ("--ell", big),
                          ("--theta", "89.99"), ("--mu", big)):
        add(["evolve", option, value])
    for items in (["--fix", "gamma=0"], ["--fix", "E0"], ["--start", "mu=nan"],
                  ["--bounds", "mu=5:1"], ["--bounds", "mu=1e-300:1e-299"],
                  ["--bounds", "ell=0:inf"], ["--theta-col", "nope"],
                  ["--data", "missing.csv"], ["--out", "/dev/null"]):
        add(["fit", *items])
    add(["bench", "--quick", "--methods", ""])
    add(["bench", "--quick", "--methods", "nope"])
    add(["bench", "--quick", "--gamma", big])
    add(["paper", "--quick", "--mu", tiny])
    add(["paper", "--quick", "--out", "FILE"], setup=make_file("FILE"))
    first = len(cases)
    _round_two(add, refused)
    return cases if not ROUND_TWO_ONLY else cases[first:]


def _write(name, content):
    def setup(folder):
        path = folder / name
        if content == "FIFO":
            os.mkfifo(path)
        elif isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content)
    return setup


def _tmpfs(size):
    def setup(folder):
        (folder / "FULL").mkdir()
        subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs",
                        str(folder / "FULL")], capture_output=True)
        if not os.path.ismount(folder / "FULL"):
            raise RuntimeError("cannot mount a tmpfs here")
    return setup


def _no_space(rc, err):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    if rc == 0 and "Error" not in err:  # it all fitted
        return None
    errors = [ln for ln in lines if not ln.startswith("wrote ")]
    if rc != 1 or len(errors) != 1 or "no space left on device writing" not in errors[0]:
        return f"exit {rc}, {lines[-1:] or 'nothing'}: not one 'no space left' line"
    return None


def _round_two(add, refused):
    """Issue 24's kinds: special files, encodings, environment, signals, full disks and
    stdout, closed pipes, API misuse."""
    numbers = "theta_deg,hstop_d\n20,3\n25,1.5\n30,1\n"
    for name, content in (("fifo", "FIFO"), ("dir", None), ("big.toml", "[parameters]\n" +
                          "#" * 200_000), ("int.toml", "[parameters]\ngamma = 1" + "0" * 400),
                          ("inf.toml", "[parameters]\nmu = 1e400"),
                          ("bom.toml", "\ufeff[parameters]\ngamma = 5.0\n"),
                          ("l1.toml", "[parameters]\n# \xe9\n".encode("latin-1")),
                          ("u16.toml", "[parameters]\ngamma = 5.0\n".encode("utf-16"))):
        setup = (lambda folder, n=name: (folder / n).mkdir()) if content is None else \
            _write(name, content)
        ok = name == "bom.toml"
        add(["shear", "--theta", "24", "--config", name], setup=setup, timeout=20,
            check=(lambda rc, err: None if rc == 0 else f"exit {rc}: a BOM is fine")
            if ok else refused)
    for value in ("", "/dev/zero", "/dev/null", "/dev/stdin"):
        add(["shear", "--theta", "24", "--config", value], check=refused, timeout=20)
        add(["fit", "--data", value], check=refused, timeout=20)
    for name, content in (("fifo.csv", "FIFO"), ("u16.csv", numbers.encode("utf-16")),
                          ("l1.csv", (numbers + "# \xe9\n").encode("latin-1")),
                          ("big.csv", numbers.replace("\n20,3", "\n20,1e300")),
                          ("tiny.csv", numbers.replace("\n20,3", "\n20,1e-300")),
                          ("one.csv", "theta_deg,hstop_d\n24,2\n24,2.1\n24,1.9\n"),
                          ("three.csv", "theta_deg,hstop_d\n20,3\n25,1.5\n30,1\n"),
                          ("comment.csv", "# a note\n" + numbers + "# end\n")):
        add(["fit", "--data", name], setup=_write(name, content), timeout=60, no_nan=True)
    add(["fit", "--data", "s.csv", "--sigma-col", "s"], timeout=60, check=refused,
        setup=_write("s.csv", "theta_deg,hstop_d,s\n20,3,1e-300\n25,1.5,1\n30,1,1\n"))
    quiet = lambda rc, err: None if rc == 0 and not [  # noqa: E731
        ln for ln in err.splitlines() if not ln.startswith("wrote ")] else f"exit {rc}: noise"
    for env in ({"MPLBACKEND": "nonsense"}, {"PYTHONIOENCODING": "latin-1"},
                {"PYTHONIOENCODING": "ascii:strict"}, {"MPLCONFIGDIR": "/proc"},
                {"LANG": "C", "LC_ALL": "C"}, {"HOME": "/nonexistent"}):
        words = " ".join(f"{k}={v}" for k, v in env.items())
        add(["hstop", "--theta", "24", "--no-data"], label=f"{words} hstop", env=env,
            check=quiet)
    for args in (["evolve", "--lambda-init", "0"], ["paper", "--quick"],
                 ["hstop", "--method", "dynamic"], ["fit"], ["profile"]):
        for number in (signal.SIGTERM, signal.SIGHUP):
            name = signal.Signals(number).name
            add(args, label=f"{name}: {' '.join(args)}", signal=number,
                after=3.0 if args[0] not in ("fit", "profile") else 0.6)
    for size in ("8k", "60k", "150k"):
        add(["hstop", "--out", "FULL/o"], label=f"full disk ({size} tmpfs): hstop",
            setup=_tmpfs(size), check=_no_space)
        add(["paper", "--quick", "--out", "FULL/o"], label=f"full disk ({size}): paper",
            setup=_tmpfs(size), check=_no_space)
    for args in (["hstop"], ["shear", "--theta", "24", "--json"], ["fit"]):
        add(args, label=f"{' '.join(args)} > /dev/full", stdout="full", check=_no_space)
    for args in (["hstop"], ["fit"], ["fit", "--list-data"], ["paper", "--quick"], ["--help"],
                 ["hstop", "--help"], []):
        add(args, label=f"{' '.join(args) or 'stzgran'} | (closed)", stdout="closed")
    add([], label="bare stzgran", check=lambda rc, err: None if rc in (0, 2) and
        "Error" not in err else f"exit {rc}: {err.strip()[:60]}")
    for code in ("stzgran.hstop(True)", "stzgran.hstop('24')", "stzgran.Parameters(gamma=True)",
                 "stzgran.Parameters(mu='1')", "stzgran.hstop(24, stzgran.Parameters(ell=-1))",
                 "stzgran.fit(np.array([[20.0, 3.0], [25.0, 1.5]]))",
                 "stzgran.fit('data/forterre-pouliquen-2003.csv', d=0)",
                 "stzgran.fit('data/forterre-pouliquen-2003.csv', d=-1)",
                 "stzgran.profile(24, True)", "stzgran.evolve(theta_deg=True)"):
        add(["-c", code], label=f"API: {code}", python=True)


#: A python -c wrapper: an InputError is the API's refusal, printed as one line on stderr.
API_CASE = ("import sys, numpy as np, stzgran\nfrom stzgran.status import InputError\n"
            "try:\n    r = {code}\nexcept (InputError, TypeError) as e:\n"
            "    sys.exit('Error: ' + str(e))\nprint('accepted:', repr(r)[:200])\n")


def _api_check(rc, err, out):
    if rc == 0 and "accepted" in out:
        return f"accepted: {out.strip()[10:80]}"
    lines = [ln for ln in err.splitlines() if ln.strip()]
    if len(lines) != 1:
        return f"{len(lines)} lines on stderr: {lines[-1][:80] if lines else ''}"
    return None


def _leftovers(folder: Path, tmp: Path, out_names, rc):
    found = [str(p.relative_to(tmp)) for p in tmp.rglob("*")]
    problems = [f"TMPDIR: {f}" for f in found]
    for name in out_names:
        out = folder / name
        if out.is_dir():
            for p in out.rglob("*"):
                if p.name.startswith(".") or ".stzgran-staging" in str(p):
                    problems.append(f"temporary {p.relative_to(folder)}")
                elif rc == 2 and p.is_file():
                    problems.append(f"file on exit 2: {p.relative_to(folder)}")
    return problems


def _out_names(argv):
    names = ["results"]
    if "--out" in argv:
        names.append(argv[argv.index("--out") + 1])
    return [n for n in names if not n.startswith("/")]


def run_case(label, argv, setup, check, timeout, interrupt_after=None, how=None):
    how = how or {}
    with tempfile.TemporaryDirectory(prefix="stzgran-bad-") as root:
        root = Path(root)
        folder, tmp = root / "cwd", root / "tmp"
        folder.mkdir()
        tmp.mkdir()
        if setup:
            try:
                setup(folder)
            except (OSError, RuntimeError) as exc:
                return None, 0.0, {}, f"skipped: {exc}"
        if how.get("python"):
            (folder / "data").symlink_to(ROOT / "data")
        env = {**os.environ, "TMPDIR": str(tmp), "MPLBACKEND": "Agg", **how.get("env", {})}
        env.setdefault("PYTHONPATH", str(ROOT))  # this checkout, whatever the folder
        interrupt_after = how.get("after", interrupt_after)
        number = how.get("signal", signal.SIGINT)
        command = ([sys.executable, "-c", API_CASE.format(code=argv[1])] if how.get("python")
                   else [sys.executable, "-m", "stzgran", *argv])
        stdout, closed = subprocess.PIPE, how.get("stdout") == "closed"
        if how.get("stdout") == "full":
            stdout = open("/dev/full", "w")
        elif closed:
            read_end, stdout = os.pipe()
            os.close(read_end)  # the reader is gone, as after `| head -1`
        start = time.perf_counter()
        proc = subprocess.Popen(command, cwd=folder, env=env,
                                stdout=stdout, stderr=subprocess.PIPE, text=True,
                                errors="replace",
                                start_new_session=True,
                                # a background shell starts jobs with SIGINT ignored;
                                # a user's terminal does not
                                preexec_fn=lambda: signal.signal(signal.SIGINT,
                                                                 signal.SIG_DFL))
        if stdout is not subprocess.PIPE:
            os.close(stdout) if closed else stdout.close()
        hang = False
        stop_time = None
        try:
            if interrupt_after is not None:
                time.sleep(interrupt_after)
                sent = time.perf_counter()
                os.killpg(proc.pid, number)
                out, err = proc.communicate(timeout=timeout)
                stop_time = time.perf_counter() - sent
            else:
                out, err = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            out, err = proc.communicate()
            hang = True
        seconds = time.perf_counter() - start
        rc = proc.returncode
        problems = {}
        if hang:
            problems["hang"] = f"no answer in {timeout:g} s"
        else:
            if "Traceback" in err:
                problems["traceback"] = err.strip().splitlines()[-1][:120]
            if "internal error" in err:  # a bug caught by the CLI's last resort
                problems["internal-error"] = err.strip().splitlines()[-1][:120]
            if WARNING_TEXT.search(err):
                problems["warning"] = WARNING_TEXT.search(err).group(0)
            allowed = {128 + number} if interrupt_after is not None else {0, 1, 2}
            allowed = {0, 141} if closed else allowed
            if rc not in allowed:
                problems["bad-exit"] = f"exit {rc}"
            lines = [ln for ln in err.splitlines() if ln.strip()]
            if rc == 2 and len(lines) != 1:
                problems["not-one-line"] = f"{len(lines)} lines on stderr"
            if closed and err.strip():
                problems["misleading"] = f"closed pipe, stderr: {lines[-1][:80]}"
            if interrupt_after is not None and (len(lines) != 1 or
                                                signal.Signals(number).name[3:] not in err
                                                and number != signal.SIGINT):
                problems["misleading"] = f"signal: {lines[-1:] or 'no message'}"
            if how.get("no_nan") and rc == 0 and re.search(r"\bnan\b", out or ""):
                problems["misleading"] = "exit 0 printing nan"
            if how.get("python"):
                problems.pop("bad-exit", None)
                complaint = _api_check(rc, err, out or "")
                if complaint:
                    problems["misleading"] = complaint
            if stop_time is not None and stop_time > 1.0:
                problems["hang"] = f"Ctrl-C took {stop_time:.2f} s"
            if check:
                complaint = check(rc, err)
                if complaint:
                    problems["misleading"] = complaint
            leaks = _leftovers(folder, tmp, _out_names(argv), rc)
            if leaks:
                problems["leak"] = f"{len(leaks)} left: {leaks[0]}"
        for mount in ("RO", "FULL"):
            if os.path.ismount(folder / mount):
                subprocess.run(["umount", str(folder / mount)], capture_output=True)
        for p in folder.rglob("*"):  # let TemporaryDirectory remove read-only folders
            if p.is_dir():
                p.chmod(0o755)
        return rc, seconds, problems, err


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timeout", type=float, default=45.0)
    parser.add_argument("--only", default=None, help="run only cases whose label has this")
    parser.add_argument("--round-two", action="store_true",
                        help="only issue 24's kinds (files, environment, signals, disks, "
                             "pipes, API)")
    args = parser.parse_args()
    global ROUND_TWO_ONLY
    ROUND_TWO_ONLY = args.round_two

    cases = [c for c in _cases() if args.only is None or args.only in c[0]]
    interrupts = [("Ctrl-C: evolve --lambda-init 0", ["evolve", "--lambda-init", "0"], None,
                   None, None, None),
                  ("Ctrl-C: paper --quick", ["paper", "--quick"], None, None, None, None),
                  ("Ctrl-C: hstop --method dynamic", ["hstop", "--method", "dynamic"], None,
                   None, None, None)]
    if args.only is not None:
        interrupts = [c for c in interrupts if args.only in c[0]]
    counts = {k: 0 for k in ("traceback", "internal-error", "warning", "leak", "hang",
                             "not-one-line", "bad-exit", "misleading")}
    failing, skipped = 0, []
    total = len(cases) + len(interrupts)
    started = time.perf_counter()
    for i, (label, argv, setup, check, timeout, how) in enumerate(cases + interrupts):
        interrupt = 3.0 if i >= len(cases) else None
        rc, seconds, problems, err = run_case(label, argv, setup, check,
                                              timeout or args.timeout,
                                              interrupt_after=interrupt, how=how)
        if rc is None:
            skipped.append(f"{label} ({err})")
        if problems:
            failing += 1
            for k in problems:
                counts[k] += 1
            detail = "; ".join(f"{k}: {v}" for k, v in problems.items())
            print(f"[{rc:>4}] {seconds:6.1f} s  {label[:70]}  ->  {detail}", flush=True)
    for line in skipped:
        print(f"skipped: {line}")
    print(f"\n{total - len(skipped)} inputs tried in {time.perf_counter() - started:.0f} s; "
          f"{failing} broke the contract; {len(skipped)} skipped")
    for k, v in counts.items():
        print(f"  {k:13s} {v}")


if __name__ == "__main__":
    main()
