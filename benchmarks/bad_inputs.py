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
- bad-exit: an exit status outside {0, 1, 2} (130 only for the Ctrl-C cases);
- misleading: a case-specific check on the message (e.g. it must not blame N when H is
  the cause) or on the exit status (an input that must be refused).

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
WARNING_TEXT = re.compile(r"RuntimeWarning|UserWarning|DeprecationWarning|overflow encountered|"
                          r"invalid value encountered|divide by zero encountered|"
                          r"warnings\.warn")


def _cases():
    """(label, argv, setup, check) tuples; setup(folder) prepares files, check(rc, err)
    returns a complaint or None."""
    big = "1e308"
    tiny = "1e-300"
    cases = []

    def add(args, setup=None, check=None, label=None, timeout=None):
        cases.append((label or " ".join(args), list(args), setup, check, timeout))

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
    return cases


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


def run_case(label, argv, setup, check, timeout, interrupt_after=None):
    with tempfile.TemporaryDirectory(prefix="stzgran-bad-") as root:
        root = Path(root)
        folder, tmp = root / "cwd", root / "tmp"
        folder.mkdir()
        tmp.mkdir()
        if setup:
            setup(folder)
        env = dict(os.environ, TMPDIR=str(tmp), MPLBACKEND="Agg")
        env.setdefault("PYTHONPATH", str(ROOT))  # this checkout, whatever the folder
        start = time.perf_counter()
        proc = subprocess.Popen([sys.executable, "-m", "stzgran", *argv], cwd=folder, env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                start_new_session=True,
                                # a background shell starts jobs with SIGINT ignored;
                                # a user's terminal does not
                                preexec_fn=lambda: signal.signal(signal.SIGINT,
                                                                 signal.SIG_DFL))
        hang = False
        stop_time = None
        try:
            if interrupt_after is not None:
                time.sleep(interrupt_after)
                sent = time.perf_counter()
                os.killpg(proc.pid, signal.SIGINT)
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
            allowed = {130} if interrupt_after is not None else {0, 1, 2}
            if rc not in allowed:
                problems["bad-exit"] = f"exit {rc}"
            lines = [ln for ln in err.splitlines() if ln.strip()]
            if rc == 2 and len(lines) != 1:
                problems["not-one-line"] = f"{len(lines)} lines on stderr"
            if stop_time is not None and stop_time > 1.0:
                problems["hang"] = f"Ctrl-C took {stop_time:.2f} s"
            if check:
                complaint = check(rc, err)
                if complaint:
                    problems["misleading"] = complaint
            leaks = _leftovers(folder, tmp, _out_names(argv), rc)
            if leaks:
                problems["leak"] = f"{len(leaks)} left: {leaks[0]}"
        if os.path.ismount(folder / "RO"):
            subprocess.run(["umount", str(folder / "RO")], capture_output=True)
        for p in folder.rglob("*"):  # let TemporaryDirectory remove read-only folders
            if p.is_dir():
                p.chmod(0o755)
        return rc, seconds, problems, err


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timeout", type=float, default=45.0)
    parser.add_argument("--only", default=None, help="run only cases whose label has this")
    args = parser.parse_args()

    cases = [c for c in _cases() if args.only is None or args.only in c[0]]
    interrupts = [("Ctrl-C: evolve --lambda-init 0", ["evolve", "--lambda-init", "0"], None,
                   None, None),
                  ("Ctrl-C: paper --quick", ["paper", "--quick"], None, None, None),
                  ("Ctrl-C: hstop --method dynamic", ["hstop", "--method", "dynamic"], None,
                   None, None)]
    if args.only is not None:
        interrupts = [c for c in interrupts if args.only in c[0]]
    counts = {k: 0 for k in ("traceback", "internal-error", "warning", "leak", "hang", "not-one-line",
                             "bad-exit", "misleading")}
    failing = 0
    total = len(cases) + len(interrupts)
    started = time.perf_counter()
    for i, (label, argv, setup, check, timeout) in enumerate(cases + interrupts):
        interrupt = 3.0 if i >= len(cases) else None
        rc, seconds, problems, err = run_case(label, argv, setup, check,
                                              timeout or args.timeout,
                                              interrupt_after=interrupt)
        if problems:
            failing += 1
            for k in problems:
                counts[k] += 1
            detail = "; ".join(f"{k}: {v}" for k, v in problems.items())
            print(f"[{rc:>4}] {seconds:6.1f} s  {label[:70]}  ->  {detail}", flush=True)
    print(f"\n{total} inputs tried in {time.perf_counter() - started:.0f} s; "
          f"{failing} broke the contract")
    for k, v in counts.items():
        print(f"  {k:13s} {v}")


if __name__ == "__main__":
    main()
