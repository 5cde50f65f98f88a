"""The numbers and option lists quoted in README.md and docs/*.md, against what runs.

Each test reads a quoted figure out of the text with a regular expression and compares it
with what the code or a cheap command gives now, so a code change that moves the number,
or a doc edit that mistypes it, fails here. (Convergence orders and accuracy tables of
the profile solver are guarded in tests/solvers/test_steady.py; timings are not deterministic and
are quoted with their machine and load, or as ratios.)
"""

import math
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from stzgran.cli import main
from stzgran.parameters import PAPER_PARAMETERS as P
from stzgran.model.stz import coulomb_angle, hstop_exact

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

@pytest.mark.parametrize("name", ["README.md", "model.md"])
def test_coulomb_angle_and_thresholds(name):
    text = README if name == "README.md" else DOCS[name]
    (phi,) = quoted(r"parameters give \*\*Φ = ([\d.]+)°\*\*", text, 1)
    assert same_to_digits(phi, coulomb_angle(P))
    pairs = quoted(r"H_stop\((\d+)°\) = ([\d.]+)", text)
    assert len(pairs) == 3
    for theta, value in pairs:
        assert same_to_digits(value, float(hstop_exact(float(theta), P))), theta


#: The README says what stzgran is and where the details are; the details live in docs/.
README_MAX_CHARS = 10_000


def test_readme_is_short():
    assert len(README) <= README_MAX_CHARS, len(README)


def test_readme_keeps_the_two_first_commands():
    """The install-and-run commands are a contract: exactly these two."""
    assert "pip install -e . && stzgran hstop --theta-range 18:32:0.5" in README
    assert "pip install -e '.[test]' && pytest" in README


def test_every_linked_doc_exists():
    for name, text in [("README.md", README), *DOCS.items()]:
        base = ROOT if name == "README.md" else ROOT / "docs"
        for target in re.findall(r"\]\(([^()#:\s]+\.(?:md|png|csv|toml))(?:#[^)]*)?\)",
                                 text):
            assert (base / target).exists(), (name, target)


#: The section of docs/architecture.md that maps the old module paths to the new ones
#: (the one place that names them on purpose).
MIGRATION_HEADING = "## Where the old modules went"


def test_no_doc_names_an_old_path():
    old = (r"stzgran/numerics|stzgran\.numerics|numerics\.|stzgran/physics\.py|"
           r"stzgran\.physics|\bphysics\.[a-z_]|stzgran/peers\.py|stzgran\.peers|"
           r"io/plotting_|stzgran\.io\.plotting|stzgran\.hstop\.[a-z]|stzgran/hstop/")
    for name, text in [("README.md", README), *DOCS.items()]:
        text = text.split(MIGRATION_HEADING)[0]
        assert not re.search(old, text), (name, re.search(old, text).group(0))


def test_the_migration_table_names_modules_that_exist():
    """Every module the migration table points to can be imported."""
    import importlib

    table = DOCS["architecture.md"].split(MIGRATION_HEADING)[1]
    for row in table.splitlines():
        if not row.startswith("| `stzgran"):
            continue
        now = row.split("|")[2]
        for module in re.findall(r"`(stzgran(?:\.[a-z_]+)+)`", now):
            importlib.import_module(module)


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
    # The defaults line of docs/bench.md's speed-and-accuracy summary (moved there from
    # the README).
    (line,) = quoted(r"defaults: linear N = (\d+), nonlinear\s+N = (\d+), rtol [\de.-]+; "
                     r"dynamic N = (\d+), t_end = 1e(\d)", DOCS["bench.md"], 1)
    assert tuple(int(v) for v in line[:3]) == (DEFAULT_N["linear"], DEFAULT_N["nonlinear"],
                                                 DEFAULT_N["dynamic"])
    assert 10.0 ** int(line[3]) == DEFAULT_T_END


def test_bench_docs_list_every_column_and_variant():
    from stzgran.io.schemas import STABILITY_COLUMNS
    from stzgran.io.schemas import WORK_PRECISION_COLUMNS as WP_COLUMNS
    from stzgran.studies import bench

    text = DOCS["bench.md"]
    wp = text[text.index("- `work_precision.csv`"):text.index("- `work_precision.png`")]
    st = text[text.index("- `stability.csv`"):text.index("- `stability.png`")]
    for column in WP_COLUMNS:
        assert f"`{column}`" in wp, column
    for column in STABILITY_COLUMNS:
        assert column in st, column
    variants = {c.variant for c in bench.hstop_cases(quick=False)} | set(bench.PROFILE_LADDERS)
    variants |= {v for v, _ in bench.profile_tolerance_ladders(quick=False)}
    variants |= {"eigen-solve", "newton-solve", "fast-kernel-apply", "dense-kernel-apply"}
    listed = set(re.findall(r"`([a-z_-]+)`", wp[wp.index("`variant`"):wp.index("`label`")]))
    assert listed - {"variant", "rel_error_estimate"} == variants  # a column named in passing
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
    """docs/fit.md's "Output on the bundled table (real)" block, line for line."""
    text = DOCS["fit.md"]
    block = text[text.index("### Output on the bundled table (real)"):]
    block = block[block.index("```\n") + 4:]
    block = block[:block.index("```")]
    lines = [ln for ln in block.splitlines() if ln.strip()]
    printed = [ln for ln in fit_output.splitlines() if not ln.startswith("wrote ")]
    assert lines == printed


def test_fit_numbers_quoted_in_prose(fit_output):
    """The Φ, ℓ, μ bound and RMS the README and docs/fit.md quote for the bundled table."""
    phi, phi_err, ell, ell_err = re.search(
        r"STZ fit: Φ = ([\d.]+)° ± ([\d.]+)°, ℓ = ([\d.]+) ± ([\d.]+)", fit_output).groups()
    mu_hi = re.search(r"μ ≤ ([\d.]+)\)", fit_output).group(1)
    rms = re.search(r"misfit: RMS ln\(H_model/H_data\) ([\d.]+)", fit_output).group(1)
    pattern = (r"(?s)Φ = ([\d.]+) ± ([\d.]+)°, ℓ = ([\d.]+) ± ([\d.]+) d.*?"
               r"\(μ ≤ ([\d.]+)\), RMS of ln\(H_model/H_data\) (\d+\.\d+)")
    # The README's line, and the same line in docs/fit.md's "At a glance".
    for text in (README, DOCS["fit.md"][:DOCS["fit.md"].index("### What is fitted")]):
        (q,) = quoted(pattern, text, 1)
        for doc_value, printed in zip(q, (phi, phi_err, ell, ell_err, mu_hi, rms)):
            assert same_to_digits(doc_value, float(printed)), (doc_value, printed)
    (q,) = quoted(r"same optimum is Φ = ([\d.]+) ± ([\d.]+)°,\s+ℓ = ([\d.]+) ± ([\d.]+) d",
                  DOCS["fit.md"], 1)
    for doc_value, printed in zip(q, (phi, phi_err, ell, ell_err)):
        assert same_to_digits(doc_value, float(printed)), (doc_value, printed)


def test_fit_docs_other_fits_quoted(tmp_path):
    """docs/fit.md's --fix mu=inf and 2002-table numbers, refitted by the command."""
    text = DOCS["fit.md"]
    runs = {"`--fix mu=inf` gives the other limit,": ["--fix", "mu=inf"],
            "On\n`--data pouliquen-forterre-2002` (9 points):":
                ["--data", "pouliquen-forterre-2002"]}
    for i, (marker, args) in enumerate(runs.items()):
        assert marker in text, marker
        quoted_text = text[text.index(marker):][:200]
        doc = re.search(r"Φ = ([\d.]+) ±\s+([\d.]+)°,\s+ℓ = ([\d.]+) ±\s+([\d.]+).*?RMS (\d+\.\d+)",
                        quoted_text, re.S).groups()
        result = CliRunner().invoke(main, ["fit", *args, "--out", str(tmp_path / str(i))])
        assert result.exit_code == 0, result.output
        out = result.output
        printed = re.search(r"STZ fit: Φ = ([\d.]+)° ± ([\d.]+)°, ℓ = ([\d.]+) ± ([\d.]+)",
                            out).groups() + (
            re.search(r"misfit: RMS ln\(H_model/H_data\) ([\d.]+)", out).group(1),)
        for doc_value, value in zip(doc, printed):
            assert same_to_digits(doc_value, float(value)), (marker, doc_value, value)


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


def test_shear_docs_pasted_output_is_what_the_command_prints(tmp_path):
    doc = _block_after(DOCS["shear.md"], "```console\n$ stzgran shear --theta 20 --theta 24")
    assert doc == _printed(["shear", "--theta", "20", "--theta", "24"], tmp_path)


def test_readme_python_example_runs_and_its_comments_hold():
    (block,) = re.findall(r"```python\n(.*?)```", README, re.S)
    names = {}
    exec(compile(block, "README.md", "exec"), names)  # noqa: S102 (our own README)
    assert names["p"].status == "converged"
    for line in block.splitlines():  # "# 17.7945 (degrees)", "# ≈ [3.089, …]", "# \"jammed\""
        code, _, comment = line.partition("#")
        numbers = re.findall(r"\d+\.\d+", comment)
        if code.startswith(("coulomb_angle", "hstop([")) and numbers:
            values = eval(code, names)  # noqa: S307
            for text, value in zip(numbers, [values] if code.startswith("c") else values):
                assert same_to_digits(text, float(value)), (line, value)
        if '"jammed"' in comment:
            assert eval(code, names) == "jammed"  # noqa: S307


def test_api_walkthrough_runs_as_shown():
    """Every ``python`` block of docs/api.md, in order, as one doctest."""
    import doctest

    blocks = re.findall(r"```python\n(.*?)```", DOCS["api.md"], re.S)
    assert len(blocks) >= 8
    test = doctest.DocTestParser().get_doctest("\n".join(blocks), {}, "docs/api.md",
                                               "docs/api.md", 0)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    runner.run(test)
    assert runner.failures == 0 and runner.tries >= 30


def test_profile_docs_pasted_output_is_what_the_command_prints(tmp_path):
    doc = _block_after(DOCS["profile.md"], "the default command\nprints:")
    assert doc == _printed(["profile", "--quiet"], tmp_path)


def test_evolve_docs_pasted_output_is_what_the_command_prints(tmp_path):
    doc = _block_after(DOCS["evolve.md"], "```console\n$ stzgran evolve --theta 24 --H 1.5")
    printed = _printed(["evolve", "--theta", "24", "--H", "1.5", "--t-end", "1e4"], tmp_path)
    # Everything but the wall time, which is the machine's.
    wall = re.compile(r"\d+\.\d+ s$")
    assert [wall.sub("… s", ln) for ln in doc] == [wall.sub("… s", ln) for ln in printed]


def test_architecture_lists_every_status_word():
    """docs/architecture.md names the whole vocabulary of stzgran.status."""
    from stzgran.status import Check, Status, Verdict

    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    missing = [m.value for enum in (Status, Verdict, Check) for m in enum
               if f"`{m.value}`" not in text]
    assert not missing, missing
