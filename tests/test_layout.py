"""The glove and gist packages import only down the pipeline (no circles), and re-export every name."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import gist_sim.gist
import gist_sim.glove
from gist_sim.paths import REPO_ROOT

#: Each package's modules, lowest first: a module may import only modules before it.
ORDER = {
    "glove": ["errors", "channels", "recording", "text", "reader", "cyberglove_csv", "npz", "dbks", "manus",
              "ninapro", "cyberglove3", "vmg30", "formats"],
    "gist": ["paper", "tracking", "potts", "robust", "params", "schema", "combine", "presets"],
}  # fmt: skip


def imported_modules(path: Path) -> set[str]:
    """The gist_sim.* modules a file imports (`from gist_sim.glove import text`: gist_sim.glove.text)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("gist_sim"):
            folder = REPO_ROOT.joinpath(*node.module.split("."))
            for alias in node.names:
                is_module = (folder / f"{alias.name}.py").is_file()
                found.add(f"{node.module}.{alias.name}" if is_module else node.module)
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names if alias.name.startswith("gist_sim"))
    return found


@pytest.mark.parametrize("package", sorted(ORDER))
def test_modules_import_only_lower_modules(package: str) -> None:
    order = ORDER[package]
    folder = REPO_ROOT / "gist_sim" / package
    assert sorted(p.stem for p in folder.glob("*.py")) == sorted([*order, "__init__"])
    for k, name in enumerate(order):
        imports = imported_modules(folder / f"{name}.py")
        assert f"gist_sim.{package}" not in imports, f"{name} imports its own package"
        above = {f"gist_sim.{package}.{m}" for m in order[k:]}
        assert not imports & above, f"{package}.{name} imports {sorted(imports & above)}"
    if package == "glove":  # the glove comes before the gist
        imports = set().union(*(imported_modules(folder / f"{m}.py") for m in order))
        assert not any(i.startswith("gist_sim.gist") for i in imports)


@pytest.mark.parametrize("package", [gist_sim.glove, gist_sim.gist])
def test_every_listed_name_is_importable_from_the_package(package: object) -> None:
    missing = [name for name in package.__all__ if not hasattr(package, name)]
    assert not missing
