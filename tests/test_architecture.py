"""The package's shape, checked over the whole tree in a handful of tests: imports point
one way (cli → studies → solvers/model → basics), the command line only parses, calls a
study and writes, ``import stzgran`` and ``stzgran --help`` load no numpy, and no module
imports another module's private name.

Every import form counts: ``import stzgran.x``, ``from stzgran.x import y``,
``from stzgran import x`` (the room is ``x``) and relative imports.
"""

import ast
import subprocess
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "stzgran"
TOP = "stzgran"

#: Rank of each room; a module may import only from rooms of lower or equal rank.
LAYER_RANK = {
    "status": 0,
    "parameters": 1, "regression": 1,
    "io": 2, "model": 2, "budget": 2,
    "solvers": 4,
    "fitting": 5, "posterior": 6,
    "plotting": 7,
    "studies": 8,
    "api": 9, "cli": 9,
    "__main__": 10,
}
#: What the command line may import: it parses, calls a study and writes.
CLI_MAY_IMPORT = {"cli", "studies", "io", "parameters", "status", "budget", TOP}

def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def room_of(module: str) -> str:
    """'stzgran.solvers.mesh' → 'solvers'; 'stzgran' → 'stzgran'."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else TOP


def _absolute(node: ast.ImportFrom, here: str, is_package: bool) -> str:
    if not node.level:
        return node.module or ""
    base = (here if is_package else here.rpartition(".")[0]).split(".")
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports_of(source: str, here: str, is_package: bool):
    """(module, name) for every stzgran import of ``source`` (the module ``here``); name
    is None for ``import stzgran.x``, and ``from stzgran import x`` yields
    ("stzgran.x", None)."""
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == TOP or alias.name.startswith(TOP + "."):
                    yield alias.name, None
        elif isinstance(node, ast.ImportFrom):
            module = _absolute(node, here, is_package)
            if not (module == TOP or module.startswith(TOP + ".")):
                continue
            for alias in node.names:
                if module == TOP or (node.level and not node.module):
                    yield f"{module}.{alias.name}", None   # from stzgran import x
                else:
                    yield module, alias.name


def _modules():
    """(path relative to stzgran/, module name, parsed imports, source) of every module."""
    for path in sorted(PACKAGE.rglob("*.py")):
        source = path.read_text(encoding="utf-8")
        here = module_name(path)
        yield (str(path.relative_to(PACKAGE)), here,
               list(imports_of(source, here, path.name == "__init__.py")), source)


def test_imports_point_down_and_the_cli_only_calls_studies():
    wrong = []
    for rel, here, imports, _ in _modules():
        room = room_of(here)
        assert room in LAYER_RANK or room == TOP, f"{rel}: unknown room {room!r}"
        for module, _name in imports:
            there = room_of(module)
            if room == TOP or there in (TOP, "__version__"):
                continue
            if LAYER_RANK[there] > LAYER_RANK[room]:
                wrong.append(f"{rel} ({room}) imports {module} ({there})")
            if room == "cli" and there not in CLI_MAY_IMPORT:
                wrong.append(f"{rel} imports {module}: the command line parses, calls a "
                             "study and writes")
    assert not wrong, "\n".join(wrong)


def test_no_module_imports_another_modules_private_name():
    wrong = []
    for rel, here, imports, source in _modules():
        for module, name in imports:
            if name and name.startswith("_") and not name.startswith("__") and module != here:
                wrong.append(f"{rel}: from {module} import {name}")
        # module._name, for a module bound by ``import stzgran.x as m`` or
        # ``from stzgran.x import m``
        bound = {alias.asname or alias.name.split(".")[0]
                 for node in ast.walk(ast.parse(source))
                 if isinstance(node, (ast.Import, ast.ImportFrom))
                 for alias in node.names
                 if isinstance(node, ast.Import) and alias.name.startswith(TOP)
                 or isinstance(node, ast.ImportFrom) and (node.module or "").startswith(TOP)}
        for node in ast.walk(ast.parse(source)):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id in bound and node.attr.startswith("_")
                    and not node.attr.startswith("__")):
                wrong.append(f"{rel}: {node.value.id}.{node.attr}")
    assert not wrong, "\n".join(wrong)


def test_the_import_reader_resolves_every_form():
    source = ("from stzgran import plotting\nfrom .. import fitting\nimport stzgran.cli\n"
              "from . import mesh\nimport numpy\nfrom .mesh import _grading\n")
    found = set(imports_of(source, "stzgran.solvers.steady", is_package=False))
    assert found == {("stzgran.plotting", None), ("stzgran.fitting", None),
                     ("stzgran.cli", None), ("stzgran.solvers.mesh", None),
                     ("stzgran.solvers.mesh", "_grading")}


def test_import_stzgran_and_the_help_load_no_numerical_library():
    code = ("import sys, stzgran\n"
            "heavy = ('numpy', 'scipy', 'pandas', 'matplotlib')\n"
            "print(sorted(m for m in heavy if m in sys.modules))\n"
            "from click.testing import CliRunner\nfrom stzgran.cli import main\n"
            "for args in ([], ['shear'], ['hstop'], ['profile'], ['evolve']):\n"
            "    assert CliRunner().invoke(main, [*args, '--help']).exit_code == 0\n"
            "print(sorted(m for m in heavy if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=PACKAGE.parent,
                         capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["[]", "[]"]
