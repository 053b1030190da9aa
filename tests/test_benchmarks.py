"""The benchmarks are not run by the suite (they take minutes to hours), but each must still
import and parse its options as the code stands: every script's `--help`, in one fresh
interpreter, and every name a script imports from the package, at its top or inside a function
(a moved or renamed function fails here). What breaks only while
measuring (`benchmarks/deploy.py` once called `open_port` without the line settings it had
lost the defaults of) shows only when the benchmark is run. And the seed table, which needs no
measurement, is rebuilt from the files in the repo."""

from __future__ import annotations

import subprocess
import sys

from tests.conftest import ROOT

BENCH = ROOT / "benchmarks"
LIBRARIES = {"results"}  # imported by the others, no command line of its own

HELP_ALL = """
import contextlib, io, runpy, sys
failed = []
for path in sys.argv[1:]:
    saved, out = list(sys.path), io.StringIO()
    sys.argv, sys.path[0:0] = [path, "--help"], [str(__import__("pathlib").Path(path).parent)]
    try:
        with contextlib.redirect_stdout(out):
            runpy.run_path(path, run_name="__main__")
        failed.append(f"{path}: --help did not exit")
    except SystemExit as e:
        if e.code not in (0, None) or "usage:" not in out.getvalue():
            failed.append(f"{path}: exit {e.code}: {out.getvalue()[-300:]}")
    except Exception as e:
        failed.append(f"{path}: {type(e).__name__}: {e}")
    finally:
        sys.path[:] = saved
print("\\n".join(failed) or "ALL OK")
"""


def scripts() -> list:
    return sorted(p for p in BENCH.glob("*.py") if p.stem not in LIBRARIES)


def test_every_benchmark_imports_and_parses_its_options():
    assert len(scripts()) >= 20
    r = subprocess.run([sys.executable, "-c", HELP_ALL, *map(str, scripts())], cwd=ROOT,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip().splitlines()[-1] == "ALL OK", r.stdout


def test_every_name_a_benchmark_imports_from_the_package_is_there():
    """`--help` exits before the imports inside functions run: each `from pickplace... import
    name`, wherever it stands in a script, names a module and an attribute that exist."""
    import ast
    import importlib.util

    missing = []
    for path in scripts():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("pickplace"):
                mod = importlib.import_module(node.module)
                missing += [f"{path.name}:{node.lineno}: {node.module}.{a.name}"
                            for a in node.names if not hasattr(mod, a.name)
                            and not (hasattr(mod, "__path__")  # a submodule of a package
                                     and importlib.util.find_spec(f"{node.module}.{a.name}"))]
            elif isinstance(node, ast.Import):
                for a in node.names:
                    if a.name.startswith("pickplace") and importlib.util.find_spec(a.name) is None:
                        missing.append(f"{path.name}:{node.lineno}: {a.name}")
    assert not missing, missing


def test_the_seed_table_is_what_its_command_writes(tmp_path):
    """experiments/results/detect_seeds.md is benchmarks/seeds.py's output on the committed
    detect files: rerun, it gives the same bytes, and its means are the files' means."""
    out = tmp_path / "seeds.md"
    r = subprocess.run([sys.executable, str(BENCH / "seeds.py"), "--out", str(out)], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert out.read_text() == (ROOT / "experiments" / "results" / "detect_seeds.md").read_text()
    real = next(ln for ln in out.read_text().splitlines() if ln.startswith("| **mean**"))
    assert real.split("|")[2].strip() == "**93.4**"  # (95.5 + 92.4 + 92.4) / 3
