"""The numbers and option lists quoted in README.md and docs/*.md, against what runs.

Each test reads a quoted figure out of the text with a regular expression and compares it
with what the code or a cheap command gives now, so a code change that moves the number,
or a doc edit that mistypes it, fails here. (Convergence orders and accuracy tables of
the profile solver are guarded in tests/test_steady.py; timings are not deterministic and
are quoted with their machine and load, or as ratios.)
"""

import math
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from stzgran.cli import main
from stzgran.parameters import PAPER_PARAMETERS as P
from stzgran.physics import coulomb_angle, hstop_exact

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
DOCS = {p.name: p.read_text(encoding="utf-8") for p in (ROOT / "docs").glob("*.md")}


def quoted(pattern, text, count=None):
    """The groups of every match of ``pattern`` in ``text`` (at least one match)."""
    found = re.findall(pattern, text)
    assert found, f"not quoted any more: {pattern!r}"
    if count is not None:
        assert len(found) == count, found
    return found


def same_to_digits(quoted_text, value):
    """A quoted decimal agrees with value to the digits it shows."""
    digits = len(quoted_text.split(".")[1]) if "." in quoted_text else 0
    return abs(float(quoted_text) - value) <= 0.5 * 10 ** -digits * (1 + 1e-9)


# ------------------------------------------------------------------ closed forms

def test_readme_coulomb_angle_and_thresholds():
    (phi,) = quoted(r"The paper's parameters give \*\*Φ = ([\d.]+)°\*\*", README, 1)
    assert same_to_digits(phi, coulomb_angle(P))
    pairs = quoted(r"H_stop\((\d+)°\) = ([\d.]+)", README)
    assert len(pairs) == 3
    for theta, value in pairs:
        assert same_to_digits(value, float(hstop_exact(float(theta), P))), theta


def test_near_coulomb_asymptote_constants():
    # H_stop ≈ πℓ/√(A'(Φ)(θ − Φ)) − 2ℓ with A' per degree.
    phi = coulomb_angle(P)
    z = math.tan(math.radians(phi))
    a_prime = (P.gamma * (math.tanh(P.mu * z) + P.mu * z / math.cosh(P.mu * z) ** 2)
               / math.cos(math.radians(phi)) ** 2 * math.pi / 180)
    prefactor = math.pi * P.ell / math.sqrt(a_prime)
    for text in (README, DOCS["hstop.md"]):
        for pre, offset in quoted(r"(\d+\.\d+)/√\(θ − Φ \[°\]\)\s*[−-]\s*(\d+\.\d+)", text):
            assert same_to_digits(pre, prefactor) and same_to_digits(offset, 2 * P.ell)
    (quoted_a,) = quoted(r"A'\(Φ\) = ([\d.]+) per degree", DOCS["hstop.md"], 1)
    assert same_to_digits(quoted_a, a_prime)
    # The log-log slope of H_stop against θ − Φ over 1e-3 … 1e-6°, as quoted.
    import numpy as np

    deltas = np.array([1e-3, 1e-4, 1e-5, 1e-6])
    slope = np.polyfit(np.log(deltas), np.log(hstop_exact(phi + deltas, P)), 1)[0]
    for text in (README, DOCS["hstop.md"]):
        (value,) = quoted(r"log-log slope (?:of )?−(\d\.\d+)", text, 1)
        assert same_to_digits(value, -slope), (value, slope)


# ------------------------------------------------------------------ option lists

def test_hstop_docs_list_the_cli_methods_and_defaults():
    from stzgran.cli.hstop import CLI_METHODS, DEFAULT_N, DEFAULT_T_END

    (methods,) = quoted(r"`--method ([a-z-]+(?:\|[a-z-]+)+)`", DOCS["hstop.md"], 1)
    assert tuple(methods.split("|")) == CLI_METHODS
    lin, non, dyn = (int(v) for v in quoted(
        r"default\s+(\d+) / (\d+) / (\d+)\), `--t-end`", DOCS["hstop.md"], 1)[0])
    assert (lin, non, dyn) == (DEFAULT_N["linear"], DEFAULT_N["nonlinear"],
                               DEFAULT_N["dynamic"])
    (t_end,) = quoted(r"`--t-end` \(horizon of the dynamic method, model time units, "
                      r"default\s+([\de.+]+)\)", DOCS["hstop.md"], 1)
    assert float(t_end) == DEFAULT_T_END
    # The README's defaults line.
    (line,) = quoted(r"defaults: linear N = (\d+), nonlinear\s+N = (\d+), rtol [\de.-]+; "
                     r"dynamic N = (\d+), t_end = 1e(\d)", README, 1)
    assert tuple(int(v) for v in line[:3]) == (DEFAULT_N["linear"], DEFAULT_N["nonlinear"],
                                                 DEFAULT_N["dynamic"])
    assert 10.0 ** int(line[3]) == DEFAULT_T_END


def test_bench_docs_list_every_column_and_variant():
    from stzgran.cli.bench import STABILITY_COLUMNS, WP_COLUMNS
    from stzgran.studies import bench

    text = DOCS["bench.md"]
    wp = text[text.index("- `work_precision.csv`"):text.index("- `work_precision.png`")]
    st = text[text.index("- `stability.csv`"):text.index("- `stability.png`")]
    for column in WP_COLUMNS:
        assert f"`{column}`" in wp, column
    for column in STABILITY_COLUMNS:
        assert column in st, column
    variants = {c.variant for c in bench.hstop_cases(quick=False)} | set(bench.PROFILE_LADDERS)
    variants |= {"eigen-solve", "newton-solve", "fast-kernel-apply", "dense-kernel-apply"}
    listed = set(re.findall(r"`([a-z-]+)`", wp[wp.index("`variant`"):wp.index("`label`")]))
    assert listed - {"variant"} == variants
    # And no column the CSV lacks: every other `name` quoted in the entry is a study
    # or a variant.
    named = set(re.findall(r"`([a-z_-]+)`", wp))
    assert named - set(WP_COLUMNS) <= {"hstop", "profile", "cost"} | variants, \
        named - set(WP_COLUMNS)


def test_no_pasted_test_counts_or_times():
    for name, text in [("README.md", README), *DOCS.items()]:
        assert not re.search(r"\d+ tests\b", text), name


# ------------------------------------------------------------------ stzgran fit

@pytest.fixture(scope="module")
def fit_output(tmp_path_factory):
    out = tmp_path_factory.mktemp("fit")
    result = CliRunner().invoke(main, ["fit", "--out", str(out)])
    assert result.exit_code == 0, result.output
    return result.output


def test_fit_docs_pasted_output_is_what_the_command_prints(fit_output):
    text = DOCS["fit.md"]
    block = text[text.index("The command reports:"):]
    block = block[block.index("```\n") + 4:]
    block = block[:block.index("```")]
    lines = [ln for ln in block.splitlines() if ln.strip()]
    assert len(lines) == 2
    for line in lines:
        assert line in fit_output, line


def test_fit_numbers_quoted_in_prose(fit_output):
    (gm, gm_err, ell, ell_err), = quoted(
        r"data constrain γ·μ·ℓ\^-0\.03 = ([\d.]+) \(±([\d.]+) %\), γ\^0\.01·μ\^0\.01·ℓ = "
        r"([\d.]+) \(±([\d.]+) %\)", fit_output, 1)
    prose = [(DOCS["fit.md"], r"fixes γμ \(precisely γ·μ·ℓ\^-0\.03\) = ([\d.]+) \(±([\d.]+) %\) "
              r"and ℓ\s+\(precisely γ\^0\.01·μ\^0\.01·ℓ\) = ([\d.]+) \(±([\d.]+) %\)"),
             (README, r"γμ = ([\d.]+) \(±([\d.]+) %\) and ℓ = ([\d.]+) \(±([\d.]+) %\)")]
    for text, pattern in prose:
        for q in quoted(pattern, text, 1):
            for doc_value, printed in zip(q, (gm, gm_err, ell, ell_err)):
                assert same_to_digits(doc_value, float(printed)), (doc_value, printed)
    # RMS values of the README's comparison line.
    stz = float(re.search(r"STZ fit:.*?RMS ([\d.]+);", fit_output).group(1))
    paper = float(re.search(r"paper .*?RMS ([\d.]+);", fit_output).group(1))
    ngf = float(re.search(r"NGF:.*?RMS ([\d.]+)", fit_output).group(1))
    (q,) = quoted(r"STZ fit ([\d.]+), the paper's\s+\(10\.23, 0\.98, 0\.99\) ([\d.]+), "
                  r"NGF ([\d.]+)", README, 1)
    for doc_value, printed in zip(q, (stz, paper, ngf)):
        assert same_to_digits(doc_value, printed), (doc_value, printed)


# ------------------------------------------------------------------ pasted output blocks

def _block_after(text, marker):
    """The lines of the first fenced block after ``marker``, without the ``$`` command
    line and the ``wrote …`` lines (their folder is the reader's)."""
    rest = text[text.index(marker):]
    rest = rest[rest.index("```"):]
    body = rest[rest.index("\n") + 1:rest.index("```", 3)]
    return [ln for ln in body.splitlines()
            if ln.strip() and not ln.startswith("$ ") and not ln.startswith("wrote ")]


def _printed(args, tmp_path):
    result = CliRunner().invoke(main, [*args, "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    return [ln for ln in result.output.splitlines() if not ln.startswith("wrote ")]


def test_profile_docs_pasted_output_is_what_the_command_prints(tmp_path):
    doc = _block_after(DOCS["profile.md"], "the default command\nprints:")
    assert doc == _printed(["profile", "--quiet"], tmp_path)


def test_evolve_docs_pasted_output_is_what_the_command_prints(tmp_path):
    doc = _block_after(DOCS["evolve.md"], "```console\n$ stzgran evolve --theta 24 --H 1.5")
    printed = _printed(["evolve", "--theta", "24", "--H", "1.5", "--t-end", "1e4"], tmp_path)
    # Everything but the wall time, which is the machine's.
    wall = re.compile(r"\d+\.\d+ s$")
    assert [wall.sub("… s", ln) for ln in doc] == [wall.sub("… s", ln) for ln in printed]


def test_fit_docs_results_table():
    """docs/fit.md's table of fits to the two bundled tables, refitted here."""
    import numpy as np

    from stzgran.io.data import bundled_table_path, load_hstop_table
    from stzgran.numerics.fitting import fit_empirical_law, fit_ngf, fit_stz

    text = DOCS["fit.md"]
    table = text[text.index("| model (parameters fitted)"):]
    table = table[:table.index("\n\n")]
    rows = {ln.split("|")[1].strip(): [c.strip() for c in ln.split("|")[2:4]]
            for ln in table.splitlines()[2:]}
    fp, pf = (load_hstop_table(bundled_table_path(name)) for name in (
        "hstop_forterre_pouliquen_2003.csv", "hstop_pouliquen_forterre_2002.csv"))

    def rms(theta, h, p):
        return float(np.sqrt(np.mean(np.log(hstop_exact(theta, p) / h) ** 2)))

    def first_number(cell):
        return re.match(r"([\d.e-]+)", cell).group(1)

    checks = {
        "STZ fit (γ, μ, ℓ)": [fit_stz(t.theta_deg, t.hstop).rms for t in (fp, pf)],
        "STZ, paper's (10.23, 0.98, 0.99), nothing fitted": [
            rms(t.theta_deg, t.hstop, P) for t in (fp, pf)],
        "empirical law (L, θ1, θ2)": [fit_empirical_law(t.theta_deg, t.hstop).rms
                                      for t in (fp, pf)],
        "NGF (A·d, μs)": [fit_ngf(t.theta_deg, t.hstop).rms for t in (fp, pf)],
    }
    for label, values in checks.items():
        for cell, value in zip(rows[label], values):
            assert same_to_digits(first_number(cell), value) or (
                "e" in cell and float(first_number(cell)) == pytest.approx(value, rel=0.05)), \
                (label, cell, value)
    fixed = {"STZ, γ = 10.23, μ = 0.98 fixed, ℓ fitted (ℓ = 3.15)": {"gamma": 10.23, "mu": 0.98},
             "STZ, μ = 0.98 fixed (γ = 6.956 ± 0.029, ℓ = 1.128 ± 0.092)": {"mu": 0.98},
             "STZ, ℓ = 0.99 fixed (γ = 4.27, μ = 1.75)": {"ell": 0.99}}
    for label, fix in fixed.items():
        res = fit_stz(fp.theta_deg, fp.hstop, fixed=fix)
        assert same_to_digits(rows[label][0], res.rms), (label, res.rms)
        for name, value in re.findall(r"(γ|μ|ℓ) = ([\d.]+)(?! fixed)", label):
            key = {"γ": "gamma", "μ": "mu", "ℓ": "ell"}[name]
            if key not in fix:
                assert same_to_digits(value, res.values[key]), (label, name, res.values[key])
        for name, err in re.findall(r"(γ|μ|ℓ) = [\d.]+ ± ([\d.]+)", label):
            key = {"γ": "gamma", "μ": "mu", "ℓ": "ell"}[name]
            assert same_to_digits(err, res.std_errors[key]), (label, name)
