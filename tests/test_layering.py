"""The import layering of design.md, checked on the source text (no import side effects)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "tirdtrack"

# package -> packages of ours it may import (docs/design.md, "Package layout").
ALLOWED: dict[str, set[str]] = {
    "core": set(),
    "config": {"core"},
    "io": {"core"},
    "sim": {"core", "io", "convert"},
    "convert": {"core", "io"},
    "data": {"core", "io", "config", "sim"},
    "models": {"core", "config"},
    "train": {"core", "config", "data", "models", "io", "sim", "track", "eval"},
    "track": {"core", "io", "models", "config"},
    "eval": {"core", "io", "config"},
    "live": {"core", "config", "io", "convert", "models", "track"},
    "annotate": {"core", "io", "config", "models", "track", "train", "eval"},
    # the demo (a module, not a package): simulate, track with the shipped model, score, render
    "demo": {"core", "io", "sim", "track", "eval"},
    "cli": {
        "core",
        "config",
        "io",
        "sim",
        "convert",
        "data",
        "models",
        "train",
        "track",
        "eval",
        "live",
        "annotate",
        "demo",
    },
}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    pkg_parts = path.relative_to(SRC).parts
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("tirdtrack."):
                    out.add(a.name.split(".")[1])
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0 and node.module and node.module.startswith("tirdtrack."):
                out.add(node.module.split(".")[1])
            elif node.level > 0:
                # Relative import: resolve against the file's package.
                base = list(pkg_parts[:-1])
                up = node.level - 1
                base = base[: len(base) - up] if up else base
                target = base + (node.module.split(".") if node.module else [])
                if target:
                    out.add(target[0])
    return out


def _files(pkg: str) -> list[Path]:
    """The source files of a package, or the one file of a top-level module (``demo.py``)."""
    module = SRC / f"{pkg}.py"
    return [module] if module.is_file() else sorted((SRC / pkg).rglob("*.py"))


def test_every_top_level_package_and_module_is_checked() -> None:
    names = {p.stem for p in SRC.glob("*.py") if p.stem != "__init__"}
    names |= {p.name for p in SRC.iterdir() if (p / "__init__.py").is_file()}
    assert names == set(ALLOWED), f"add to ALLOWED: {sorted(names - set(ALLOWED))}"


@pytest.mark.parametrize("pkg", sorted(ALLOWED))
def test_package_imports_respect_layering(pkg: str) -> None:
    bad = []
    for f in _files(pkg):
        for dep in _imports(f) - {pkg} - ALLOWED[pkg]:
            bad.append(f"{f.relative_to(SRC)} imports tirdtrack.{dep}")
    assert not bad, "layering violations (docs/design.md):\n" + "\n".join(bad)


def test_nothing_imports_cli() -> None:
    for f in SRC.rglob("*.py"):
        if f.relative_to(SRC).parts[0] != "cli":
            assert "cli" not in _imports(f), f"{f} imports tirdtrack.cli"


def _module_of(path: Path) -> str:
    rel = path.relative_to(SRC).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def _module_imports(path: Path, modules: set[str]) -> set[str]:
    """Modules of ours that ``path`` imports anywhere (top level, inside functions, under
    ``TYPE_CHECKING``): every one of them is an edge of the import graph."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = _module_of(path).split(".")
    if path.name != "__init__.py":
        package = package[:-1]
    out: set[str] = set()

    def add(name: str) -> None:
        if name in modules:
            out.add(name)

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("tirdtrack."):
                    add(a.name.removeprefix("tirdtrack."))
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                if not (node.module or "").startswith("tirdtrack."):
                    continue
                base = node.module.removeprefix("tirdtrack.").split(".")
            else:
                base = package[: len(package) - (node.level - 1)] + (
                    node.module.split(".") if node.module else []
                )
            add(".".join(base))
            for a in node.names:  # ``from . import submodule``
                add(".".join([*base, a.name]))
    return out


def test_no_import_cycles_between_modules() -> None:
    # package __init__ files re-export their modules; only module-to-module edges count
    files = {
        _module_of(f): f
        for f in SRC.rglob("*.py")
        if f.name != "__init__.py" and f != SRC / "__init__.py"
    }
    graph = {m: _module_imports(f, set(files)) - {m} for m, f in files.items()}
    state: dict[str, int] = {}
    cycles: list[str] = []

    def visit(m: str, stack: list[str]) -> None:
        state[m] = 1
        for dep in sorted(graph[m]):
            if state.get(dep) == 1:
                cycles.append(" -> ".join([*stack[stack.index(dep) :], dep]))
            elif dep not in state:
                visit(dep, [*stack, dep])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert not cycles, "import cycles:\n" + "\n".join(cycles)
