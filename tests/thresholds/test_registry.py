"""The one list of H_stop methods, the dispatch through it, the result protocol, and what a
run of the default method imports."""

import dataclasses
import subprocess
import sys

import pytest

from stzgran.parameters import STZParameters
from stzgran.solvers import threshold_methods as registry
from stzgran.solvers.thresholds import (
    DEFAULT_T_END, SOLVERS, HstopResult, default_intervals, find_threshold, hstop_at,
)
from stzgran.status import Outcome, Status

P = STZParameters()


def _fresh(code: str) -> str:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True).stdout.strip()


def test_registry_and_hstop_help_load_no_numpy():
    code = ("import sys, stzgran.solvers.threshold_methods\nfrom stzgran.cli import main\n"
            "try:\n    main(['hstop', '--help'])\nexcept SystemExit:\n    pass\n"
            "print(sorted(m for m in ('numpy', 'scipy', 'pandas', 'matplotlib') "
            "if m in sys.modules))")
    assert _fresh(code).splitlines()[-1] == "[]"


def test_the_registry_is_the_one_list():
    names = [m.name for m in registry.METHODS]
    assert tuple(names) == registry.METHOD_NAMES and len(set(names)) == len(names)
    assert registry.CLI_METHOD_NAMES == ("exact", "linear", "nonlinear", "dynamic")
    assert registry.VERDICT_METHOD_NAMES == ("linear", "nonlinear", "dynamic")
    assert set(SOLVERS) == set(registry.METHOD_NAMES)
    assert registry.DEFAULT_METHOD in registry.CLI_METHOD_NAMES
    from stzgran.studies.hstop import CLI_METHOD_NAMES

    assert CLI_METHOD_NAMES == registry.CLI_METHOD_NAMES


@pytest.mark.parametrize("method", ["exact", "exact-bisection", "linear"])
def test_dispatch_gives_a_frozen_outcome_with_a_status_member(method):
    res = hstop_at(24.0, P, method, rtol=1e-8)
    assert isinstance(res, HstopResult) and isinstance(res, Outcome)
    assert res.ok and res.method == method and isinstance(res.status, Status)
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.hstop = 1.0


def test_ok_is_status_ok_on_a_missed_rtol():
    # The case: linear at N = 20 cannot meet 1e-12.
    res = hstop_at(24.0, P, "linear", rtol=1e-12, N=20)
    assert res.status == Status.TOLERANCE_NOT_MET
    assert res.ok is False and res.ok == res.status.ok


def test_the_closed_form_loads_no_solver():
    code = ("import sys; from stzgran.parameters import STZParameters; "
            "from stzgran.solvers.thresholds import hstop_sweep; "
            "hstop_sweep([20.0, 24.0], STZParameters(), 'exact'); "
            "print(sorted(m for m in ('stzgran.solvers.steady', 'stzgran.solvers.dynamics', "
            "'pandas') if m in sys.modules))")
    assert _fresh(code) == "[]"


def test_the_default_command_loads_no_pandas_and_no_solver(tmp_path):
    """The whole default sweep, bundled table overlay and PNG included (README's first
    command): the closed form needs no steady solver, no time integrator and no pandas."""
    out = tmp_path / "out"
    code = ("import sys\nfrom stzgran.cli import main\n"
            f"try:\n    main(['hstop', '--quiet', '--out', {str(out)!r}])\n"
            "except SystemExit as stop:\n    assert stop.code == 0, stop.code\n"
            "print(sorted(m for m in ('pandas', 'stzgran.solvers.steady', "
            "'stzgran.solvers.dynamics') if m in sys.modules))")
    assert _fresh(code).splitlines()[-1] == "[]"
    assert (out / "hstop.csv").is_file() and (out / "hstop.png").is_file()


def test_the_help_defaults_are_the_librarys():
    from stzgran.studies import hstop as study

    assert study.DEFAULT_N == {m: default_intervals(m) for m in study.DEFAULT_N}
    assert study.DEFAULT_T_END == DEFAULT_T_END
    assert study.DEFAULT_RTOL == registry.DEFAULT_RTOL


def test_root_result_is_a_frozen_outcome():
    res = find_threshold(lambda H: H - 3.0, 1.0, 1e-10)
    assert res.ok and res.status is Status.CONVERGED and isinstance(res, Outcome)
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.hstop = 0.0
    failed = find_threshold(lambda H: 1.0, 1.0, 1e-10)
    assert not failed.ok and failed.status is Status.NO_BRACKET
