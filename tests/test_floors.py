"""The house's floors: a library package imports only its own floor and the ones below it, and
never an entry point; so `data/` never imports `evaluation/`, and the deployed path's floors
never reach the training's."""

from __future__ import annotations

import ast
from pathlib import Path

import pickplace

PKG = Path(pickplace.__file__).parent
# Lowest first. A package may import the packages of its floor and of every floor below.
FLOOR = {
    "errors": 0, "atomic": 0, "paper": 0,
    "detections": 1, "schema": 1, "vision": 1,
    "data": 2, "runtime": 2, "models": 2,
    "evaluation": 3, "arm": 3,
    "training": 4, "studio": 4,
}


def imported(path: Path) -> set[str]:
    """The pickplace packages or top-level modules a file imports, at any depth."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                 [node.module] if isinstance(node, ast.ImportFrom) and node.module else [])
        out |= {n.split(".")[1] for n in names if n.startswith("pickplace.")}
    return out


def is_entry(path: Path) -> bool:
    """A command: a top-level module with no floor, a `__main__.py`, or a file on the CLI."""
    rel = path.relative_to(PKG)
    return ((len(rel.parts) == 1 and rel.stem not in FLOOR) or rel.name == "__main__.py"
            or "cli" in imported(path))


def library() -> list[tuple[Path, str]]:
    files = [p for p in sorted(PKG.glob("*/**/*.py")) if not is_entry(p)]
    files += [PKG / f"{m}.py" for m in FLOOR if (PKG / f"{m}.py").is_file()]
    return [(p, p.relative_to(PKG).parts[0].removesuffix(".py")) for p in files]


def test_every_package_has_a_floor():
    packages = {p.name for p in PKG.iterdir() if (p / "__init__.py").is_file()}
    assert packages <= set(FLOOR), sorted(packages - set(FLOOR))


def test_no_library_file_imports_upward_or_an_entry_point():
    bad = []
    for path, pkg in library():
        for m in imported(path) - {pkg}:
            if m not in FLOOR:
                bad.append(f"{path.relative_to(PKG)} imports the entry point pickplace.{m}")
            elif FLOOR[m] > FLOOR[pkg]:
                bad.append(f"{path.relative_to(PKG)} (floor {FLOOR[pkg]}) imports {m} "
                           f"(floor {FLOOR[m]})")
    assert not bad, "\n".join(bad)


def test_data_never_imports_evaluation_or_training():
    reach = {m for path, pkg in library() if pkg == "data" for m in imported(path)}
    assert not reach & {"evaluation", "training", "models", "arm", "studio"}
    assert {"vision", "errors"} <= reach  # the walk sees data's imports at all


def test_the_walker_sees_an_import_inside_a_function(tmp_path):
    """A lazy import counts: a data file that imports evaluation in a function is seen."""
    bad = tmp_path / "pickplace" / "data" / "x.py"
    bad.parent.mkdir(parents=True)
    bad.write_text("def f():\n    from pickplace.evaluation.match import match\n")
    assert imported(bad) == {"evaluation"}


def sim_imports(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                 [node.module] if isinstance(node, ast.ImportFrom) and node.module else [])
        out |= {n for n in names if n.startswith("pickplace.arm.sim")}
    return out


def test_the_real_cell_is_free_of_the_simulator():
    """Only the one factory (Layout.bench) names the simulator; the cell, the console, the
    runner and the protocols drive whatever controller they are given."""
    arm = PKG / "arm"
    users = {str(p.relative_to(arm)) for p in arm.rglob("*.py")
             if "sim" not in p.relative_to(arm).parts and sim_imports(p)}
    assert users == {"layout.py"}
    assert sim_imports(arm / "layout.py") == {"pickplace.arm.sim.bench"}
