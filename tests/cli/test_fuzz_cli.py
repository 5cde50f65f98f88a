"""CLI fuzz test: generated option values for every command never break the bad-input
contract.

For each example: exit status in {0, 1, 2}; no ``Traceback``, no "internal error" and no
raw warning (numpy's RuntimeWarning or any other) on stderr; nothing left in TMPDIR; on
exit 2 the one-line refusal every bad-input test checks (``assert_bad_input``: no --out
folder); on exit 1 either no file or a sidecar whose status marks the failure. Values range over the whole double range, NaN, ±inf, empty strings, Unicode
and huge lists. Cheap base settings (small meshes, short horizons, a --max-seconds
budget on the long commands) keep the default run under a minute; the slow variant
explores more examples.
"""

import json
import os
import re
import shutil
import tempfile
import warnings
from pathlib import Path

import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stzgran.cli import main
from stzgran.plotting.figures import agg_pyplot
from stzgran.status import Status

# Import the heavy libraries once, up front: a --max-seconds budget that runs out in the
# middle of a first import would leave a half-imported module behind in this process
# (a real command is a fresh process, so only the in-process fuzz needs this).
agg_pyplot()
import pandas  # noqa: E402,F401
import scipy.integrate  # noqa: E402,F401
import scipy.optimize  # noqa: E402,F401
import scipy.sparse.linalg  # noqa: E402,F401

#: Numbers as a user could type them: across the double range, special values, integers.
NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.floats(min_value=1e-3, max_value=100).map(lambda x: f"{x:.4g}"),
    st.sampled_from(["0", "-0", "1e-320", "5e-324", "1e308", "-1e308", "nan", "inf", "-inf",
                     "1e-300", "1e300", "3.5", "89.99", "90", "", " ", "1e", "0x10", "５",
                     "1_000", "١٢"]),
    st.integers(min_value=-10**20, max_value=10**20).map(str),
)
#: Anything at all, including control characters and astral-plane Unicode.
TEXT = st.text(min_size=0, max_size=8)
#: Comma-separated lists: short or huge.
LISTS = st.one_of(
    st.lists(NUMBERS, min_size=0, max_size=4).map(",".join),
    st.integers(min_value=101, max_value=5000).map(lambda n: ",".join(["5"] * n)),
)
PARAMETERS = ("--gamma", "--mu", "--ell", "--E0", "--alpha", "--eps0")

#: Per command: base arguments that keep a valid run cheap, and the options fuzzed.
COMMANDS = {
    "shear": (["--theta", "24"], {"--theta": NUMBERS, **{p: NUMBERS for p in PARAMETERS}}),
    "profile": (["--H", "5", "--N", "200"],
                {"--theta": NUMBERS, "--H": st.one_of(NUMBERS, LISTS), "--N": NUMBERS,
                 "--tol": NUMBERS, "--model": TEXT, "--rtol": NUMBERS,
                 "--method": st.sampled_from(["auto", "spectral", "differences", "nope", ""]),
                 **{p: NUMBERS for p in PARAMETERS}}),
    "hstop": (["--theta", "24", "--no-data"],
              {"--theta": NUMBERS, "--theta-range": st.one_of(TEXT, st.tuples(
                  NUMBERS, NUMBERS, NUMBERS).map(":".join)), "--rtol": NUMBERS,
               "--method": st.sampled_from(["exact", "linear", "nope", ""]),
               **{p: NUMBERS for p in PARAMETERS}}),
    "evolve": (["--t-end", "10", "--N", "32", "--n-out", "3", "--max-seconds", "5"],
               {"--theta": NUMBERS, "--H": NUMBERS, "--t-end": NUMBERS, "--N": NUMBERS,
                "--n-out": NUMBERS, "--lambda-init": NUMBERS, "--perturbation": NUMBERS,
                "--rtol": NUMBERS, "--H-init": NUMBERS, "--max-seconds": NUMBERS,
                **{p: NUMBERS for p in PARAMETERS}}),
    "fit": (["--max-seconds", "10"],
            {"--theta-col": TEXT, "--hstop-col": TEXT, "--max-seconds": NUMBERS,
             **{p: NUMBERS for p in PARAMETERS}}),
    "bench": (["--quick", "--methods", "exact", "--max-seconds", "3"],
              {"--methods": TEXT, "--max-seconds": NUMBERS,
               **{p: NUMBERS for p in PARAMETERS}}),
    "paper": (["--quick", "--max-seconds", "3"],
              {"--max-seconds": NUMBERS, **{p: NUMBERS for p in PARAMETERS}}),
}
#: Examples per command in the default run (bench and paper cost seconds each).
EXAMPLES = {"shear": 60, "profile": 25, "hstop": 40, "evolve": 15, "fit": 8, "bench": 4,
            "paper": 4}
#: Text of a raw Python/numpy warning (our own warnings are one ``Warning: …`` line).
RAW_WARNING = re.compile(r"RuntimeWarning|UserWarning|overflow encountered|invalid value "
                         r"encountered|divide by zero encountered|warnings\.warn")
#: Failure statuses a sidecar may carry when a command exits 1 with its files written.
FAILURE_STATUSES = (Status.TOLERANCE_NOT_MET, Status.NOT_CONVERGED)


def _arguments(name):
    base, options = COMMANDS[name]
    keys = sorted(options)
    return st.lists(st.sampled_from(keys), min_size=1, max_size=2, unique=True).flatmap(
        lambda chosen: st.tuples(*[options[k] for k in chosen]).map(
            lambda values: (base, list(zip(chosen, values)))))


def _check(name, base, pairs, assert_bad_input):
    root = Path(tempfile.mkdtemp(prefix="stzgran-fuzz-"))
    tmp, out = root / "tmp", root / "out"
    tmp.mkdir()
    args = [name, *base]
    for option, value in pairs:
        args += [f"{option}={value}"] if value.startswith("-") else [option, value]
    args += ["--out", str(out)]
    old_tmpdir, old_env = tempfile.tempdir, os.environ.get("TMPDIR")
    tempfile.tempdir, os.environ["TMPDIR"] = str(tmp), str(tmp)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            result = CliRunner().invoke(main, args)
        err = result.stderr
        assert result.exit_code in (0, 1, 2), (args, result.output)
        assert "Traceback" not in result.output, (args, result.output)
        assert "internal error" not in err, (args, err)
        assert not [w for w in caught if not issubclass(w.category, DeprecationWarning)], \
            (args, [str(w.message) for w in caught])
        assert not RAW_WARNING.search(err), (args, err)
        assert list(tmp.iterdir()) == [], (args, list(tmp.iterdir()))
        files = sorted(p for p in out.rglob("*")) if out.exists() else []
        assert not [p for p in files if p.name.startswith(".")], (args, files)
        if result.exit_code == 2:
            assert_bad_input(result, out=out)
        elif result.exit_code == 1 and files:
            sidecars = [p for p in files if p.suffix == ".json"]
            statuses = [json.loads(p.read_text()).get("status") for p in sidecars]
            assert statuses and all(s in FAILURE_STATUSES for s in statuses), (args, statuses)
    finally:
        # A run stopped by its budget between drawing and saving leaves its figure open
        # in this process (a real command exits); close it so examples do not pile up.
        agg_pyplot().close("all")
        tempfile.tempdir = old_tmpdir
        if old_env is None:
            os.environ.pop("TMPDIR", None)
        else:
            os.environ["TMPDIR"] = old_env
        shutil.rmtree(root, ignore_errors=True)


def _fuzz(name, examples, assert_bad_input, derandomize=True):
    # The default run draws the same examples every time, so that CI is reproducible; the
    # slow run draws new ones each time, to keep exploring (a new failure it finds becomes a
    # row of test_bad_input.py).
    @settings(max_examples=examples, deadline=None, database=None, derandomize=derandomize,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(case=_arguments(name))
    def run(case):
        base, pairs = case
        _check(name, base, pairs, assert_bad_input)

    run()


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_fuzz_cli(name, assert_bad_input):
    _fuzz(name, EXAMPLES[name], assert_bad_input)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_fuzz_cli_slow(name, assert_bad_input):
    _fuzz(name, 10 * EXAMPLES[name], assert_bad_input, derandomize=False)
