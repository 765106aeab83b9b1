"""gist_sim imports only down the pipeline, with no import circles; its packages re-export every name."""

from __future__ import annotations

import ast
import graphlib
from pathlib import Path

import pytest

import gist_sim.certify
import gist_sim.demo
import gist_sim.env
import gist_sim.evaluate
import gist_sim.gist
import gist_sim.glove
import gist_sim.grasp
import gist_sim.policy
import gist_sim.refine
import gist_sim.render
import gist_sim.scene
import gist_sim.sim
import gist_sim.sweep
from gist_sim.paths import REPO_ROOT

#: Each package's modules, lowest first: a module may import only modules before it.
ORDER = {
    "glove": ["errors", "channels", "recording", "text", "reader", "cyberglove_csv", "npz", "dbks", "manus",
              "ninapro", "cyberglove3", "vmg30", "formats"],
    "gist": ["paper", "tracking", "potts", "evidence", "robust_segments", "robust", "params", "schema",
             "combine", "presets"],
    "grasp": ["params", "ik", "pregrasp"],
    "policy": ["timing", "motions", "orientation", "magnitudes", "controls", "glove_readback"],
    "scene": ["caps", "compose", "groups", "cap_scene", "scene_files"],
    "certify": ["controls", "specificity", "ablation", "decision", "refinement"],
    "cli": ["arguments", "running", "commands", "__main__"],
    "sim": ["state", "stability", "result", "simulator"],
    "demo": ["kinematics", "postures", "variants", "plan", "sensor", "truth", "demonstration", "files",
             "sets", "recording_statistics"],
    "refine": ["objective", "directions", "optimiser", "carrying", "scene_evaluator", "polish", "record",
               "size_law", "refinement", "law_refinement", "robustness_study", "transfer", "history_plot"],
    "evaluate": ["metrics", "scores", "methods", "fidelity", "scoring", "sweeps", "real_data", "report",
                 "plots"],
    "render": ["backend", "frames", "strip", "joint_strip", "video", "cap_view"],
    "env": ["spaces", "task", "agent", "gym_env", "baselines", "ppo_baseline"],
    "sweep": ["extra", "config", "cells", "store", "warp", "backends", "runner", "report", "compare",
              "warp_check"],
}  # fmt: skip

#: The pipeline's stages, first first: no stage may import a later one, directly or through others.
PIPELINE = [
    "glove", "gist", "policy", "sim", "refine", "certify", "choice", "replay", "env", "thumb", "hold",
    "sweep",
]  # fmt: skip


def imported_modules(path: Path) -> set[str]:
    """The gist_sim.* modules a file imports (`from gist_sim.glove import text`: gist_sim.glove.text)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("gist_sim"):
            folder = REPO_ROOT.joinpath(*node.module.split("."))
            for alias in node.names:
                file = folder / alias.name
                is_module = file.with_suffix(".py").is_file() or (file / "__init__.py").is_file()
                found.add(f"{node.module}.{alias.name}" if is_module else node.module)
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names if alias.name.startswith("gist_sim"))
    return found


def module_name(path: Path) -> str:
    """`gist_sim/refine/record.py`: gist_sim.refine.record; a package's `__init__.py`: the package."""
    parts = path.relative_to(REPO_ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


#: Every gist_sim module and the gist_sim modules it imports (anywhere in the file, functions
#: included; a package's re-exports are its imports).
GRAPH = {module_name(p): imported_modules(p) for p in sorted((REPO_ROOT / "gist_sim").rglob("*.py"))}


def reached(module: str) -> set[str]:
    """The modules `module` imports, directly or through the modules it imports."""
    seen: set[str] = set()
    todo = [module]
    while todo:
        new = GRAPH[todo.pop()] - seen
        seen |= new
        todo += new
    return seen


def stage(name: str) -> set[str]:
    """The modules of pipeline stage `name`: the module, or the package and its modules."""
    return {m for m in GRAPH if m == f"gist_sim.{name}" or m.startswith(f"gist_sim.{name}.")}


def test_no_import_cycles() -> None:
    try:
        graphlib.TopologicalSorter(GRAPH).prepare()
    except graphlib.CycleError as error:
        pytest.fail(f"import cycle: {' -> '.join(error.args[1])}")


@pytest.mark.parametrize(
    ("lower", "later"), [(a, b) for k, a in enumerate(PIPELINE) for b in PIPELINE[k + 1 :]]
)
def test_no_stage_imports_a_later_one(lower: str, later: str) -> None:
    reaches = set().union(*(reached(m) for m in stage(lower)))
    assert stage(lower) and not reaches & stage(later), f"{lower} imports {sorted(reaches & stage(later))}"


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


@pytest.mark.parametrize(
    "package",
    [gist_sim.glove, gist_sim.gist, gist_sim.grasp, gist_sim.policy, gist_sim.scene, gist_sim.sim,
     gist_sim.demo, gist_sim.refine, gist_sim.certify, gist_sim.evaluate, gist_sim.render, gist_sim.env,
     gist_sim.sweep],  # fmt: skip
)
def test_every_listed_name_is_importable_from_the_package(package: object) -> None:
    missing = [name for name in package.__all__ if not hasattr(package, name)]
    assert not missing
