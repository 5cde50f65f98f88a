"""README.md and docs/*.md against the code, on what is deterministic only: the commands
and options they quote exist, their Python examples run as shown, the closed-form numbers
they quote agree to the digits printed, and the links resolve. Machine-dependent figures
(times, evaluation counts) come from the benchmark scripts and are not checked here.
"""

import re
import shlex
from pathlib import Path

import pytest
from click.testing import CliRunner

from stzgran.cli import main
from stzgran.model import hstop_exact
from stzgran.parameters import PAPER_PARAMETERS as P

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
DOCS = {p.name: p.read_text(encoding="utf-8") for p in (ROOT / "docs").glob("*.md")}
PAGES = [("README.md", README), *sorted(DOCS.items())]


def same_to_digits(quoted_text, value):
    """A quoted decimal agrees with value to the digits it shows."""
    digits = len(quoted_text.split(".")[1]) if "." in quoted_text else 0
    return abs(float(quoted_text) - value) <= 0.5 * 10 ** -digits * (1 + 1e-9)


def quoted_commands(text):
    """Every ``stzgran <command> …`` of a code span or a console line, split into words."""
    spans = re.findall(r"`(stzgran [^`\n]+)`", text)
    spans += re.findall(r"^\$ (stzgran [^\n]+)$", text, re.M)
    spans += re.findall(r"&&\s*(stzgran [^\n&|`]+)", text)
    for span in spans:
        try:
            words = shlex.split(span.split("#")[0])
        except ValueError:
            continue
        yield words[1:]


def test_every_quoted_command_and_option_exists():
    wrong = []
    for name, text in PAGES:
        for words in quoted_commands(text):
            if not words or words[0].startswith("-"):
                continue
            command = main.commands.get(words[0])
            if command is None:
                if re.fullmatch(r"[a-z]+", words[0]):
                    wrong.append(f"{name}: stzgran {words[0]}: no such command")
                continue
            known = {opt for p in command.params for opt in (*p.opts, *p.secondary_opts)}
            known |= {"--help", "-h"}
            for word in words[1:]:
                option = word.split("=")[0]
                if option.startswith("--") and option not in known:
                    wrong.append(f"{name}: stzgran {words[0]} {option}: no such option")
    assert not wrong, "\n".join(wrong)


def test_every_linked_doc_exists():
    for name, text in PAGES:
        base = ROOT if name == "README.md" else ROOT / "docs"
        for target in re.findall(r"\]\(([^()#:\s]+\.(?:md|png|csv|toml))(?:#[^)]*)?\)",
                                 text):
            assert (base / target).exists(), (name, target)


def test_closed_form_thresholds_quoted_at_the_papers_parameters():
    """``H_stop(24°) = 1.741``-style quotes of the README and docs/model.md."""
    for text in (README, DOCS.get("model.md", "")):
        for theta, value in re.findall(r"H_stop\((\d+)°\) = (\d+\.\d+)", text):
            assert same_to_digits(value, float(hstop_exact(float(theta), P))), theta


def test_no_pasted_test_counts():
    for name, text in PAGES:
        assert not re.search(r"\d+ tests\b|\d+ passed\b", text), name


def _block_after(text, marker):
    """The lines of the fenced block starting at ``marker``, without the ``$`` command
    line and the ``wrote …`` lines (their folder is the reader's)."""
    rest = text[text.index(marker):]
    body = rest[rest.index("\n") + 1:rest.index("```", 3)]
    return [ln for ln in body.splitlines()
            if ln.strip() and not ln.startswith(("$ ", "wrote "))]


def test_shear_docs_pasted_output_is_what_the_command_prints(tmp_path):
    """The shear cell is closed form: its printed numbers are the same on any machine."""
    doc = _block_after(DOCS["shear.md"], "```console\n$ stzgran shear --theta 20 --theta 24")
    result = CliRunner().invoke(main, ["shear", "--theta", "20", "--theta", "24", "--out",
                                       str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert doc == result.stdout.splitlines()


def test_readme_python_example_runs():
    blocks = re.findall(r"```python\n(.*?)```", README, re.S)
    for block in blocks:
        exec(compile(block, "README.md", "exec"), {})  # noqa: S102 (our own README)


@pytest.mark.parametrize("name", ["api.md"])
def test_python_walkthrough_runs_as_shown(name):
    """Every ``python`` block of the page, in order, as one doctest."""
    import doctest

    blocks = re.findall(r"```python\n(.*?)```", DOCS[name], re.S)
    test = doctest.DocTestParser().get_doctest("\n".join(blocks), {}, name, name, 0)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    runner.run(test)
    assert runner.failures == 0 and runner.tries >= 10


def test_architecture_lists_every_status_word():
    """docs/architecture.md names the whole vocabulary of stzgran.status."""
    from stzgran.status import Check, Status, Verdict

    missing = [m.value for enum in (Status, Verdict, Check) for m in enum
               if f"`{m.value}`" not in DOCS["architecture.md"]]
    assert not missing, missing
