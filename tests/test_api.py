"""The top-level Python API (stzgran.api): its examples in docs/api.md, its lazy import,
its agreement with the machinery it wraps."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("numpy", "scipy", "pandas", "matplotlib")


def _run(code):
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, env={"PYTHONPATH": str(ROOT), "PATH": ""})
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_every_api_name_has_a_tested_example_in_the_docs():
    """The API's examples live in docs/api.md, run by tests/test_docs.py."""
    import stzgran

    text = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    examples = [line for line in text.splitlines() if line.startswith(">>> ")]
    for name in stzgran.API_NAMES:
        assert any(f"{name}(" in line for line in examples), name


def test_import_stzgran_loads_nothing_heavy():
    loaded = _run("import stzgran, sys; "
                  f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))")
    assert loaded == ""


def test_the_api_names_load_on_first_use():
    code = ("import stzgran, sys\n"
            "assert 'stzgran.api' not in sys.modules\n"
            "from stzgran import Parameters, coulomb_angle, hstop, profile, evolve, fit\n"
            "assert 'stzgran.api' in sys.modules\n"
            "print(round(hstop(24.0), 4), round(coulomb_angle(Parameters()), 4))\n")
    assert _run(code) == "1.7409 17.7945"


@pytest.mark.parametrize("first", ["import stzgran.solvers.thresholds", "import stzgran.api",
                                   "import stzgran.cli", "pass"])
def test_hstop_is_the_function_whatever_is_imported_first(first):
    """The function ``stzgran.hstop`` and the module of the methods
    (``stzgran.solvers.thresholds``)
    have different names, so no import order shadows one with the other."""
    code = (f"{first}\n"
            "from stzgran import hstop\n"
            "import stzgran.solvers.threshold_methods as registry\n"
            "from stzgran.solvers import thresholds as sweep\n"
            "print(round(hstop(24.0), 4), registry.DEFAULT_METHOD, sweep.__name__)\n")
    assert _run(code) == "1.7409 exact stzgran.solvers.thresholds"


def test_unknown_attribute_is_an_attribute_error():
    import stzgran

    with pytest.raises(AttributeError):
        stzgran.no_such_name  # noqa: B018


def test_hstop_methods_agree_with_the_sweep():
    import numpy as np

    from stzgran import Parameters, hstop
    from stzgran.solvers.thresholds import hstop_sweep
    from stzgran.model import hstop_exact

    p = Parameters(mu=2.0)
    thetas = np.array([20.0, 24.0, 40.0])
    assert np.array_equal(hstop(thetas, p), hstop_exact(thetas, p))
    rows = hstop(thetas, p, method="linear")
    assert [r.hstop for r in rows] == [r.hstop for r in hstop_sweep(thetas, p, "linear")]
    assert all(r.ok for r in rows)
    assert math.isinf(hstop(10.0))
    from stzgran.status import InputError

    with pytest.raises(InputError):
        hstop(24.0, method="exact", rtol=1e-3)
    with pytest.raises(InputError):
        hstop(95.0)


def test_profile_is_the_controlled_solver_of_the_command():
    from stzgran import profile
    from stzgran.parameters import PAPER_PARAMETERS
    from stzgran.solvers.steady import controlled_profile

    p = profile(30.0, 3.0, {"mu": 1.5}, rtol=1e-7)
    ref = controlled_profile(30.0, 3.0, PAPER_PARAMETERS.with_(mu=1.5), 1e-7).profile
    assert p.ok and p.status == "converged"
    assert p.u[-1] == ref.u[-1] and p.T[0] == ref.T[0]
    assert max(p.rel_error_estimate.values()) <= 1e-7
    assert profile(24.0, 1.0).status == "jammed"


def test_fit_takes_a_dataframe_a_name_or_nothing():
    import pandas as pd

    from stzgran import fit
    from stzgran.io.tables import bundled_table_path

    frame = pd.read_csv(bundled_table_path())
    by_frame = fit(frame).stz.report
    by_name = fit("forterre-pouliquen-2003").stz.report
    default = fit().stz.report
    assert by_frame.coulomb_angle_deg == by_name.coulomb_angle_deg == default.coulomb_angle_deg
    assert by_frame.ell == by_name.ell
    renamed = frame.rename(columns={"theta_deg": "angle", "hstop_d": "H"})
    assert fit(renamed, theta_col="angle", hstop_col="H").stz.report.ell == by_frame.ell
    from stzgran.status import InputError

    with pytest.raises(InputError):
        fit(renamed)


def test_evolve_jams_below_hstop():
    from stzgran import evolve

    run = evolve(24.0, 1.5, 1e4, N=64)
    assert run.verdict == "jammed"
    assert run.t[0] == 0.0 and run.t[-1] == pytest.approx(1e4)


def test_a_missed_tolerance_is_never_ok():
    """The result protocol: ``ok`` is ``status.ok``, false for tolerance-not-met."""
    from stzgran import profile
    from stzgran.status import Status

    p = profile(24.0, 5.0, rtol=1e-12, max_N=64, method="differences", N_start=16)
    assert p.status == Status.TOLERANCE_NOT_MET and not p.ok
    assert max(p.rel_error_estimate.values()) > 1e-12
    assert len(repr(p)) < 200


def _noisy_table(noise=0.03, n=15, seed=5):
    from stzgran import Parameters, coulomb_angle
    from stzgran.model import hstop_exact

    truth = Parameters(gamma=8.0, mu=0.7, ell=1.3)
    phi = coulomb_angle(truth)
    theta = np.linspace(phi + 0.8, phi + 12.0, n)
    rng = np.random.default_rng(seed)
    return theta, hstop_exact(theta, truth) * np.exp(noise * rng.standard_normal(n))


def test_fit_reads_like_curve_fit():
    """fit(theta, h): params, interval, predict (inf below Φ, scalars for a scalar), report,
    comparison frame, warnings and a repr of a few lines."""
    import pandas as pd

    from stzgran import fit
    from stzgran.fitting import fit_identifiable

    theta, h = _noisy_table()
    res = fit(theta, h)
    ref = fit_identifiable(theta, h).parameter_intervals()
    assert set(res.params) == {"coulomb_angle_deg", "ell", "mu"}
    for name in res.params:
        assert res.params[name] == ref[name]["value"]
        assert res.interval(name) == tuple(ref[name]["interval"])
        lo, hi = res.interval(name, level=0.5)
        assert ref[name]["interval"][0] <= lo <= res.params[name] <= hi
    h_fit, lo, hi = res.predict(theta)
    assert h_fit.dtype == float and h_fit.shape == theta.shape
    np.testing.assert_allclose(np.log(h_fit), res.stz.log_h(theta), rtol=1e-14)
    assert np.all(lo < h_fit) and np.all(h_fit < hi)
    one = res.predict(float(theta[3]))
    assert all(isinstance(x, float) for x in one) and one[0] == pytest.approx(h_fit[3])
    assert res.predict(5.0) == (math.inf, math.inf, math.inf)
    # A wider level, a wider band.
    assert np.all(res.predict(theta, level=0.99)[2] > hi)
    assert isinstance(res.comparison, pd.DataFrame) and "stz" in res.comparison.index
    assert np.all(np.isfinite(res.comparison["loo_rms_log_finite"]))
    text = res.report()
    for word in ("[[Variables]]", "[[Correlations]]", "coulomb_angle_deg:", "ell:", "mu:"):
        assert word in text
    assert res.ok and res.status == "converged" and isinstance(res.warnings, tuple)
    assert len(repr(res).splitlines()) <= 4 and len(repr(res)) < 300
    # Arrays and sigma: a weighted fit.
    assert fit(list(theta), list(h), sigma=0.03 * h).stz.weighted


@pytest.mark.parametrize("fixed", [{}, {"mu": 0.0}, {"mu": math.inf}])
def test_fitted_parameters_go_straight_into_hstop_profile_and_evolve(fixed):
    from stzgran import evolve, fit, hstop, profile

    theta, h = _noisy_table()
    res = fit(theta, h, fixed=fixed)
    h_fit = res.predict(theta)[0]
    np.testing.assert_allclose(hstop(theta, res), h_fit, rtol=1e-9)
    np.testing.assert_allclose(hstop(theta, res.stz_parameters()), h_fit, rtol=1e-9)
    thick = 3.0 * h_fit[5]
    assert profile(float(theta[5]), thick, res, rtol=1e-6).ok
    if not fixed:
        assert evolve(float(theta[5]), thick, 10.0, res, N=32).ok


@pytest.mark.parametrize("call,words", [
    (lambda f, t, h: f(t), "angles were given without hstop"),
    (lambda f, t, h: f(t, h[:3]), "theta_deg has 15 values, hstop 3"),
    (lambda f, t, h: f(t, h, fixed={"gamma": 1.0}), "fixed: unknown"),
    (lambda f, t, h: f(t, h, fixed={"mu": 0.0}, bounds={"mu": (1.0, 2.0)}),
     "fixed mu with bounds mu"),
    (lambda f, t, h: f(t, h, d=-1.0), "d must be finite and positive"),
    (lambda f, t, h: f(t, h, d=True), "d must be a number"),
    (lambda f, t, h: f(t, h, sigma=[1.0]), "sigma needs 15"),
    (lambda f, t, h: f(t, h).interval("phi"), "name must be one of"),
    (lambda f, t, h: f(t, h).predict(t, level=95), "level must lie in"),
])
def test_fit_errors_speak_python(call, words):
    """API errors name the arguments, never a CLI flag."""
    from stzgran import fit
    from stzgran.status import InputError

    theta, h = _noisy_table()
    with pytest.raises(InputError) as err:
        call(fit, theta, h)
    assert words in str(err.value) and "--" not in str(err.value)


def test_fit_posterior_through_the_api():
    pytest.importorskip("emcee")
    from stzgran import fit

    theta, h = _noisy_table()
    res = fit(theta, h, posterior=True, seed=3)
    block = res.results["posterior"]
    lo, hi = block["parameters"]["coulomb_angle_deg"]["interval"]
    assert lo < res.params["coulomb_angle_deg"] < hi
    assert res.posterior.ok and "[[Posterior]]" in res.report()
    assert "posterior sampled" in repr(res)


@pytest.mark.parametrize("call,words", [
    (lambda s: s.hstop(True, method="linear"), "an angle must be a number"),
    (lambda s: s.profile(24.0, True), "H must be a number"),
    (lambda s: s.profile(True, 5.0), "an angle must be a number"),
    (lambda s: s.evolve(24.0, 3.0, True), "t_end must be a number"),
    (lambda s: s.evolve("24", 3.0, 10.0), "theta_deg must be a number"),
    (lambda s: s.Parameters(gamma=True), "parameter gamma must be a number"),
])
def test_a_bool_or_a_string_is_not_a_number(call, words):
    import stzgran
    from stzgran.status import InputError

    with pytest.raises(InputError, match=words):
        call(stzgran)
