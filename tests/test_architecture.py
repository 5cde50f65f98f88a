"""The layers import one way: cli → studies → io → numerics → physics → parameters/errors."""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "stzgran"

#: Rank of each layer; a module may import only from layers of lower or equal rank.
LAYER_RANK = {
    "errors": 0,
    "parameters": 1,
    "physics": 2,
    "peers": 2,
    "numerics": 3,
    "reference": 3,
    "io": 4,
    "studies": 5,
    "cli": 6,
    "__main__": 7,
}


def layer_of(module: str) -> str:
    """'stzgran.numerics.kernel' → 'numerics'; 'stzgran' itself → '__init__'."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def stzgran_imports(path: Path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("stzgran."):
                    yield alias.name
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module.startswith("stzgran."):
                yield node.module


MODULES = sorted(p for p in PACKAGE.rglob("*.py"))


def test_every_module_belongs_to_a_known_layer():
    for path in MODULES:
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        name = ".".join(rel.parts)
        layer = layer_of(name)
        assert layer in LAYER_RANK or layer == "__init__", f"{name}: unknown layer {layer!r}"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_point_down(path):
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    here = layer_of(".".join(rel.parts))
    if here == "__init__":
        return
    for target in stzgran_imports(path):
        there = layer_of(target)
        assert LAYER_RANK[there] <= LAYER_RANK[here], (
            f"{path.relative_to(PACKAGE)} ({here}) imports {target} ({there}): "
            "imports must point from the CLI down to the physics"
        )
