"""The arm floor imports downwards only: no entry point from the library, no planner from below."""

from __future__ import annotations

import ast
from pathlib import Path

import pickplace

PKG = Path(pickplace.__file__).parent
ENTRY = {"cli", "demo", "deploy", "evaluate", "export", "extract", "predict", "train"}


def imports(path: Path) -> set[str]:
    """Every module a file imports, at any depth (inside functions too)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
            out |= {f"{node.module}.{a.name}" for a in node.names}
    return out


def test_the_arm_library_imports_no_entry_point():
    bad = {f"{p.relative_to(PKG)}: {m}" for p in (PKG / "arm").rglob("*.py")
           for m in imports(p) if m.split(".")[:2] in ([["pickplace", e] for e in ENTRY])}
    assert not bad


def test_protocols_limits_and_runner_do_not_import_the_planner():
    below = [*(PKG / "arm" / "protocols").glob("*.py"), PKG / "arm" / "limits.py",
             PKG / "arm" / "runner.py", PKG / "arm" / "types.py"]
    assert not {p.name for p in below if "pickplace.arm.planner" in imports(p)}
