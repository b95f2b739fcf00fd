"""The package's layers (``ompl_infograsp/__init__.py``): a module imports only from its own
layer or a lower one, and the public API names resolve."""

from __future__ import annotations

import ast
from pathlib import Path

import ompl_infograsp

PKG = Path(ompl_infograsp.__file__).resolve().parent
LAYERS = [
    {"errors", "validate", "seeding", "interrupts", "kernels"},
    {"storage"},
    {"geometry"},
    {"model"},
    {"belief"},
    {"planning"},
    {"grasp"},
    {"viz"},
    {"sim"},
    {"run"},
    {"experiments"},
    {"cli", "console", "__main__", "__init__"},
]


def layer(top: str) -> int:
    return next(i for i, names in enumerate(LAYERS) if top in names)


def imports(path: Path) -> list[str]:
    """Package-internal modules ``path`` imports, as dotted names relative to the package."""
    rel = path.relative_to(PKG).with_suffix("").parts
    here = list(rel[:-1])
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - (node.level - 1)]
                mod = ".".join([*base, *([node.module] if node.module else [])])
                names = [mod] if node.module else [".".join([*base, a.name]) for a in node.names]
                out += names
            elif node.module and node.module.startswith("ompl_infograsp."):
                out.append(node.module.split(".", 1)[1])
        elif isinstance(node, ast.Import):
            out += [a.name.split(".", 1)[1] for a in node.names if a.name.startswith("ompl_infograsp.")]
    return [m for m in out if m]


def test_no_module_imports_from_a_higher_layer():
    bad = []
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG).with_suffix("").parts
        src = rel[0]
        for target in imports(path):
            if layer(target.split(".")[0]) > layer(src):
                bad.append(f"{'/'.join(rel)} -> {target}")
    assert bad == []


def test_every_module_is_in_a_layer():
    tops = {p.relative_to(PKG).with_suffix("").parts[0] for p in PKG.rglob("*.py")}
    assert all(any(t in names for names in LAYERS) for t in tops), tops


def test_public_api_resolves():
    assert ompl_infograsp.__all__ and all(getattr(ompl_infograsp, n) is not None for n in ompl_infograsp.__all__)
