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


@pytest.mark.parametrize("pkg", sorted(ALLOWED))
def test_package_imports_respect_layering(pkg: str) -> None:
    bad = []
    for f in sorted((SRC / pkg).rglob("*.py")):
        for dep in _imports(f) - {pkg} - ALLOWED[pkg]:
            bad.append(f"{f.relative_to(SRC)} imports tirdtrack.{dep}")
    assert not bad, "layering violations (docs/design.md):\n" + "\n".join(bad)


def test_nothing_imports_cli() -> None:
    for f in SRC.rglob("*.py"):
        if f.relative_to(SRC).parts[0] != "cli":
            assert "cli" not in _imports(f), f"{f} imports tirdtrack.cli"
