"""The rooms import one way, from the command line down to the errors.

Every import form counts: ``import stzgran.x``, ``from stzgran.x import y``,
``from stzgran import x`` (the room is ``x``) and relative imports (resolved against the
importing module). A module may import only from rooms of lower or equal rank.
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "stzgran"

#: Rank of each room; a module may import only from rooms of lower or equal rank.
LAYER_RANK = {
    "errors": 0,
    "status": 0,
    "parameters": 1,
    "regression": 1,
    "io": 2,
    "model": 2,
    "discretisation": 3,
    "solvers": 4,
    "thresholds": 5,
    "analysis": 6,
    "plotting": 7,
    "studies": 8,
    "api": 9,
    "cli": 9,
    "__main__": 10,
}
#: ``stzgran`` itself: its ``__init__`` loads nothing (the API is resolved lazily), so any
#: room may read ``stzgran.__version__``.
TOP = "stzgran"


def module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def room_of(module: str) -> str:
    """'stzgran.discretisation.kernel' → 'discretisation'; 'stzgran' → 'stzgran'."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else TOP


def imports_of(source: str, here: str, is_package: bool):
    """Every stzgran module ``source`` (the module ``here``) imports, in absolute form,
    whatever the syntax; ``from stzgran import x`` yields ``stzgran.x``."""
    package = here if is_package else here.rpartition(".")[0]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == TOP or alias.name.startswith(TOP + "."):
                    yield alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            if module == TOP or (node.level and module.count(".") < 1):
                for alias in node.names:  # from stzgran import x: the room is x
                    yield f"{module}.{alias.name}"
            elif module.startswith(TOP + "."):
                if node.level and not node.module:  # from . import x
                    for alias in node.names:
                        yield f"{module}.{alias.name}"
                else:
                    yield module


def stzgran_imports(path: Path):
    return imports_of(path.read_text(encoding="utf-8"), module_name(path),
                      path.name == "__init__.py")


MODULES = sorted(PACKAGE.rglob("*.py"))


def test_every_module_belongs_to_a_known_room():
    for path in MODULES:
        room = room_of(module_name(path))
        assert room in LAYER_RANK or room in {TOP, "__init__", "__version__"}, \
            f"{path}: unknown room {room!r}"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_point_down(path):
    here = room_of(module_name(path))
    if here == TOP:
        return
    for target in stzgran_imports(path):
        there = room_of(target)
        if there in {TOP, "__version__"}:
            continue
        assert LAYER_RANK[there] <= LAYER_RANK[here], (
            f"{path.relative_to(PACKAGE)} ({here}) imports {target} ({there}): "
            "imports must point from the command line down to the errors"
        )


def test_the_reader_resolves_every_import_form():
    source = ("from stzgran import plotting\nfrom ..studies import fit\nimport stzgran.cli\n"
              "from . import empirical\nfrom .. import thresholds\nimport numpy\n"
              "from .empirical import ngf_hstop\n")
    found = set(imports_of(source, "stzgran.model.stz", is_package=False))
    assert found == {"stzgran.plotting", "stzgran.studies", "stzgran.cli",
                     "stzgran.model.empirical", "stzgran.thresholds"}
    rooms = {room_of(m) for m in found}
    assert rooms == {"plotting", "studies", "cli", "model", "thresholds"}


def test_a_relative_import_upwards_is_caught(tmp_path):
    source = "from ..studies.fit import run_fit_study\n"
    (target,) = imports_of(source, "stzgran.model.stz", is_package=False)
    assert LAYER_RANK[room_of(target)] > LAYER_RANK["model"]


#: What the command line may import: it parses, calls a study and writes.
CLI_MAY_IMPORT = {"studies", "io", "errors", "parameters", "status", "cli", TOP}


@pytest.mark.parametrize("path", sorted((PACKAGE / "cli").glob("*.py")),
                         ids=lambda p: p.name)
def test_the_cli_imports_only_studies_io_errors_parameters_and_status(path):
    for target in stzgran_imports(path):
        assert room_of(target) in CLI_MAY_IMPORT, (
            f"cli/{path.name} imports {target}: the command line parses, calls a study "
            "and writes; the work belongs in a study")


#: A module of one purpose stays under about this many lines.
MAX_MODULE_LINES = 400


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_modules_stay_small(path):
    lines = len(path.read_text(encoding="utf-8").splitlines())
    rel = str(path.relative_to(PACKAGE))
    assert lines <= MAX_MODULE_LINES, f"{rel}: {lines} lines; split it by purpose"
