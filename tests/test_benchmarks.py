"""The benchmark scripts stay runnable as the package changes: every name they take from
movingforce exists, and those with options answer --help.

Running them is the benchmarks' own job (minutes each, docs/benchmarks.md); this catches the
drift that made a script fail long after the API it called had moved.
"""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"
SCRIPTS = sorted(BENCHMARKS.glob("*.py"))


def _package_names(tree: ast.AST) -> list[tuple[str, str, int]]:
    """(module, name, line) of every ``from movingforce... import name`` and every
    ``mf.name`` / ``movingforce.name`` attribute of the package's top level."""
    aliases = set()
    found = []
    # an import in an `except ImportError:` handler is the fallback for another checkout's
    # layout (a benchmark timed against an older commit), not a name of this one
    fallbacks = {id(inner) for node in ast.walk(tree) if isinstance(node, ast.Try)
                 for handler in node.handlers
                 if "ImportError" in ast.unparse(handler.type or ast.Name("ImportError"))
                 or "ModuleNotFoundError" in ast.unparse(handler.type)
                 for inner in ast.walk(handler)}
    for node in ast.walk(tree):
        if id(node) in fallbacks:
            continue
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("movingforce"):
            found += [(node.module, alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.Import):
            aliases |= {alias.asname or alias.name for alias in node.names
                        if alias.name == "movingforce"}
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                and node.value.id in aliases):
            found.append(("movingforce", node.attr, node.lineno))
    return found


@pytest.mark.parametrize("script", SCRIPTS, ids=[s.name for s in SCRIPTS])
def test_every_name_a_benchmark_takes_from_the_package_exists(script):
    tree = ast.parse(script.read_text())
    missing = []
    for module, name, line in _package_names(tree):
        owner = importlib.import_module(module)
        if not hasattr(owner, name):
            try:
                importlib.import_module(f"{module}.{name}")
            except ImportError:
                missing.append(f"{script.name}:{line}: {module}.{name}")
    assert not missing, missing


WITH_OPTIONS = [s for s in SCRIPTS if "argparse" in s.read_text()]


@pytest.mark.parametrize("script", WITH_OPTIONS, ids=[s.name for s in WITH_OPTIONS])
def test_a_benchmark_with_options_answers_help(script):
    done = subprocess.run([sys.executable, str(script), "--help"], capture_output=True,
                          text=True, timeout=120, cwd=BENCHMARKS)
    assert done.returncode == 0 and "usage" in done.stdout, done.stderr[-2000:]


@pytest.mark.parametrize("script", SCRIPTS, ids=[s.name for s in SCRIPTS])
def test_no_benchmark_calls_a_module(script):
    """A name imported from the package and called is a function or class, not a module (a
    function moved into a module of its own name leaves the old import working until the
    call)."""
    import types

    tree = ast.parse(script.read_text())
    called = {node.func.id for node in ast.walk(tree)
              if isinstance(node, ast.Call) and isinstance(node.func, ast.Name)}
    modules = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("movingforce"):
            try:
                owner = importlib.import_module(node.module)
            except ImportError:  # another checkout's layout (a fallback): the test above
                continue
            for alias in node.names:
                if (alias.asname or alias.name) in called and isinstance(
                        getattr(owner, alias.name, None), types.ModuleType):
                    modules.append(f"{script.name}:{node.lineno}: {node.module}.{alias.name}")
    assert not modules, modules
