"""The documentation as a user reaches it: its code blocks run, its names exist.

Oracles: the shell and the interpreter (a block a reader pastes must exit 0), and the import
system (a dotted name a docstring or a page names must import and resolve by getattr, so a
name left behind by a move or a rename fails here instead of misleading a reader).

Convention (docs/architecture.md, "Documentation"): in README.md and docs/*.md a fenced block
whose info string is ``bash``, ``console``, ``sh`` or ``python`` runs, in a fresh temporary
folder, the blocks of one page in order in the same folder (a later block may read what an
earlier one wrote); blocks tagged ``text``, ``toml``, ``csv``, ``json`` or nothing do not run.
The README's blocks run in the default suite; the blocks of docs/ are slower (longer records,
more vehicles) and run under ``@pytest.mark.slow``. The lines ``make demo``, ``make test``,
``pip install -e ...`` and ``. .venv/bin/activate`` are the setup a reader runs once in a
clone and are skipped here.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import movingforce

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
PACKAGE = SRC / "movingforce"
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
RUNNABLE = {"bash", "console", "sh", "python"}
FENCE = re.compile(r"^```([\w-]*)[^\n]*\n(.*?)^```", re.M | re.S)
#: the setup a reader runs once in a clone, not in an empty folder
SETUP = re.compile(r"^\s*(make (demo|test)|pip install -e|\. \.venv/bin/activate)\b.*$", re.M)


def blocks(page: Path) -> list[tuple[str, str, int]]:
    """(language, code, line) of every runnable fenced block of a page, in order."""
    text = page.read_text(encoding="utf-8")
    return [(m.group(1), m.group(2), text.count("\n", 0, m.start()) + 1)
            for m in FENCE.finditer(text) if m.group(1) in RUNNABLE]


def environment(bin_dir: Path) -> dict[str, str]:
    """The environment of a reader who ran ``make demo``: the package importable, the
    ``movingforce`` command on the PATH (a shim running this interpreter on this source)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(SRC), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env["PATH"] = os.pathsep.join([str(bin_dir), env.get("PATH", "")])
    env["MPLBACKEND"] = "Agg"
    return env


def shim(folder: Path) -> Path:
    """A ``movingforce`` executable, as ``pip install -e .`` installs it."""
    bin_dir = folder / "bin"
    bin_dir.mkdir()
    script = bin_dir / "movingforce"
    script.write_text(f'#!/bin/sh\nexec "{sys.executable}" -m movingforce.cli "$@"\n')
    script.chmod(0o755)
    return bin_dir


def run_page(page: Path, tmp_path: Path) -> None:
    """Run every runnable block of ``page`` in order in one temporary folder."""
    found = blocks(page)
    assert found, f"{page.name} has no runnable block"
    work = tmp_path / "work"
    work.mkdir()
    env = environment(shim(tmp_path))
    for language, code, line in found:
        if language == "python":
            command = [sys.executable, "-c", code]
        else:
            code = SETUP.sub("", code)
            if not code.strip():
                continue
            command = ["bash", "-euo", "pipefail", "-c", code]
        done = subprocess.run(command, cwd=work, env=env, capture_output=True, text=True,
                              timeout=600)
        assert done.returncode == 0, (
            f"{page.name}:{line} ({language}) exited {done.returncode}\n"
            f"--- code\n{code}\n--- stdout\n{done.stdout[-3000:]}\n"
            f"--- stderr\n{done.stderr[-3000:]}")


def test_every_readme_block_runs(tmp_path):
    run_page(ROOT / "README.md", tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("page", [p for p in PAGES[1:] if blocks(p)], ids=lambda p: p.name)
def test_every_docs_block_runs(page, tmp_path):
    run_page(page, tmp_path)


def test_every_toml_block_is_toml():
    """Oracle: the standard library's TOML parser - a block a reader copies into a file is
    TOML (the keys themselves are checked where the blocks run)."""
    bad = []
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        for m in FENCE.finditer(text):
            if m.group(1) == "toml":
                try:
                    tomllib.loads(m.group(2))
                except tomllib.TOMLDecodeError as error:
                    bad.append(f"{page.name}:{text.count(chr(10), 0, m.start()) + 1}: {error}")
    assert bad == []


def test_the_block_convention_sees_what_it_should():
    """Oracle: a hand-written page - the convention runs bash and python blocks, skips toml and
    text, and the setup lines."""
    page = ("```bash\nmake demo\nls\n```\n```toml\n[a]\n```\n```text\nx\n```\n"
            "```python\nprint(1)\n```\n")
    found = [(m.group(1), m.group(2)) for m in FENCE.finditer(page) if m.group(1) in RUNNABLE]
    assert [lang for lang, _ in found] == ["bash", "python"]
    assert SETUP.sub("", found[0][1]).strip() == "ls"


# ---- dotted names -------------------------------------------------------------------------

ROLE = re.compile(r":(?:func|class|mod|meth|data|attr|exc|obj):`~?([\w.][\w.\s]*?)(?:\(\))?`")
BACKTICKED = re.compile(r"``?(movingforce(?:\.\w+)+)(?:\(\))?``?")


def module_names() -> list[str]:
    out = []
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(SRC).with_suffix("").parts
        out.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return sorted(out)


MODULES = module_names()


def here(module, attr: str) -> bool:
    """Whether a module is where a name lives: a function or class defined in it, or one it
    re-exports on purpose (its ``__all__``) - a name that only passes through an import (the
    old home of a moved function) does not count."""
    obj = getattr(module, attr, None)
    if not (inspect.isfunction(obj) or inspect.isclass(obj)):
        return True
    return obj.__module__ == module.__name__ or attr in getattr(module, "__all__", ())


def lookup(dotted: str, strict: bool = True):
    """The object a dotted name names: the longest importable module prefix, then getattr;
    a dataclass field or an annotated attribute of a class counts. ``strict``: a name only
    imported into the module (see :func:`here`) does not. Raises LookupError."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        for i, attr in enumerate(parts[cut:]):
            if i == 0 and strict and not here(obj, attr):
                raise LookupError(dotted)
            if hasattr(obj, attr):
                obj = getattr(obj, attr)
            elif (isinstance(obj, type) and i == len(parts[cut:]) - 1 and (
                    attr in getattr(obj, "__dataclass_fields__", {})
                    or any(attr in getattr(k, "__annotations__", {}) for k in obj.__mro__))):
                return dataclasses.MISSING
            else:
                raise LookupError(dotted)
        return obj
    raise LookupError(dotted)


def resolves(name: str, module: str | None, owner: str = "") -> bool:
    """Whether a reference resolves the way Sphinx's Python domain would look it up: in the
    class or module it is written in (and the enclosing module or package), absolutely, or
    under a module of the package whose dotted name ends with its first part
    (``files.with_site``)."""
    name = " ".join(name.split()).rstrip("()")
    bare = name.lstrip(".")
    tries = [(bare, True), (f"movingforce.{bare}", True), (f"builtins.{bare}", True)]
    if module:
        # the module (and class) a name is written in sees its imports too, as its reader does
        parts = module.split(".")
        own = len(parts) - (1 if owner else 0)
        tries = [(".".join(parts[:cut] + [bare]), cut < own)
                 for cut in range(len(parts), 0, -1)] + tries
    first = bare.split(".")[0]
    tries += [(m.rpartition(".")[0] + "." + bare, True) for m in MODULES
              if "." in m and m.rpartition(".")[2] == first]
    for candidate, strict in tries:
        try:
            lookup(candidate, strict)
            return True
        except LookupError:
            continue
    return False


def docstrings(path: Path) -> list[tuple[int, str, str]]:
    """(line, text, enclosing class or "") of the module's, classes' and functions' docstrings
    and of its comments (a comment names things too)."""
    source = path.read_text(encoding="utf-8")
    out = []

    def visit(node, owner):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            text = ast.get_docstring(node, clean=False)
            if text:
                here = node.name if isinstance(node, ast.ClassDef) else owner
                out.append((getattr(node, "lineno", 1), text, here))
        inner = node.name if isinstance(node, ast.ClassDef) else owner
        for child in ast.iter_child_nodes(node):
            visit(child, inner)

    visit(ast.parse(source), "")
    out += [(n, line, "") for n, line in enumerate(source.splitlines(), 1) if "#" in line]
    return out


def references() -> list[tuple[str, str, str | None, str]]:
    """(where, name, module (and class) it is written in, the class) of every dotted
    reference in the package's docstrings and comments and in the pages."""
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(SRC).with_suffix("").parts
        module = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        for line, text, owner in docstrings(path):
            where = f"{path.relative_to(ROOT)}:{line}"
            context = f"{module}.{owner}" if owner else module
            found += [(where, m.group(1), context, owner) for m in ROLE.finditer(text)]
            found += [(where, m.group(1), None, "") for m in BACKTICKED.finditer(text)]
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        for m in list(ROLE.finditer(text)) + list(BACKTICKED.finditer(text)):
            where = f"{page.relative_to(ROOT)}:{text.count(chr(10), 0, m.start()) + 1}"
            found.append((where, m.group(1), None, ""))
    return found


def test_the_references_are_found():
    """The scan sees the references it is meant to check (a regex that matched nothing would
    make the next test pass vacuously)."""
    names = {name for _, name, _, _ in references()}
    assert "movingforce.identification.frame.identify_record" in names
    assert len(names) > 100


def test_every_dotted_name_in_the_docs_resolves():
    """Oracle: the import system. A stale name (a function moved into another wing, renamed,
    removed) is listed with the file and line that names it."""
    stale = sorted({f"{where}: {name}" for where, name, module, owner in references()
                    if not name.startswith(("os.", "scipy.", "numpy.", "np."))
                    and not resolves(name, module, owner)})
    assert stale == []


def test_the_resolver_fails_a_stale_name():
    """Oracle: names that do not exist - the check can fail."""
    assert not resolves("movingforce.formats.files.no_such_name", None)
    assert not resolves("operator.modal_filters", "movingforce.model.bridge")
    assert not resolves("movingforce.formats.files.atomic_output", None)  # imported there only
    assert resolves("outputs.atomic_output", "movingforce.formats.files")
    assert resolves("movingforce.model.operator.MovingForceOperator.adjoint", None)
    assert resolves(".bridge.Beam", "movingforce.model")


# ---- the public API ----------------------------------------------------------------------

def test_the_public_api_reaches_the_methods():
    """``movingforce.get_method`` and ``movingforce.method_names`` reach the registry, and the
    identification package's modules stay importable beside the ``identify`` function."""
    names = movingforce.method_names()
    assert {"smoother", "tikhonov", "interpretive", "static", "influence_line"} <= set(names)
    assert movingforce.DEFAULT_METHOD in names
    for name in names:
        method = movingforce.get_method(name)
        assert method.name == name
        assert callable(method.solve)
    assert callable(movingforce.identify)
    frame = importlib.import_module("movingforce.identification.frame")
    assert frame.Identification is movingforce.Identification


def test_identify_from_the_package_top():
    """Oracle: the closed form of the static method - constant loads on a noise-free record
    of a model crossed by prescribed constant forces are identified exactly (to round-off)."""
    scenario = movingforce.example_scenario("table1")
    spec = scenario.vehicle
    weights = (60000.0, 90000.0)
    forced = scenario.with_changes(vehicles=(dataclasses.replace(
        spec, model=movingforce.ForcedVehicle(spec.layout, weights)),))
    result = movingforce.identify(forced, movingforce.simulate(forced).record, method="static")
    assert result.axle_weights == pytest.approx(weights, rel=1e-3)
    assert result.gross_weight == pytest.approx(sum(weights), rel=1e-3)
    assert isinstance(result, movingforce.Identification)


# ---- file paths --------------------------------------------------------------------------

PY_PATH = re.compile(r"(?<![\w./-])((?:[\w-]+/)*[\w-]+\.py)\b")


def test_every_python_file_named_exists():
    """Oracle: the repository's files - a ``.py`` path named in a page or a docstring (whole,
    or as the tail of a path: ``methods/static.py``) is a file of the repository, so a module
    moved into a wing is not named at its old address."""
    files = [p.relative_to(ROOT).as_posix() for p in ROOT.rglob("*.py")
             if not {".venv", ".git"} & set(p.parts)]
    texts = [(page.name, page.read_text(encoding="utf-8")) for page in PAGES]
    texts += [(f"{path.relative_to(ROOT)}:{line}", text)
              for path in sorted(PACKAGE.rglob("*.py")) for line, text, _ in docstrings(path)]
    missing = sorted({f"{where}: {m.group(1)}" for where, text in texts
                      for m in PY_PATH.finditer(text)
                      if not any(f == m.group(1) or f.endswith("/" + m.group(1))
                                 for f in files)})
    assert len(texts) > 100
    assert missing == []


# ---- links -------------------------------------------------------------------------------

LINK = re.compile(r"\]\(([^)\s]+)\)")


def anchor(heading: str) -> str:
    """The anchor a Markdown renderer gives a heading: lower case, punctuation dropped,
    spaces as hyphens."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def test_every_link_stays_in_the_repository_and_arrives():
    """Oracle: the files themselves - every link of a page names a file of the repository (no
    address outside it) and, with ``#``, one of that file's headings."""
    broken, checked = [], 0
    for page in PAGES:
        for target in LINK.findall(page.read_text(encoding="utf-8")):
            checked += 1
            path, _, fragment = target.partition("#")
            if "://" in target or target.startswith("mailto:"):
                broken.append(f"{page.name}: {target} (outside the repository)")
                continue
            file = (page.parent / path).resolve() if path else page
            if not file.is_file():
                broken.append(f"{page.name}: {target} (no such file)")
            elif fragment:
                headings = re.findall(r"^#+ (.+)$", file.read_text(encoding="utf-8"), re.M)
                if fragment not in {anchor(h) for h in headings}:
                    broken.append(f"{page.name}: {target} (no such heading)")
    assert checked > 10
    assert broken == []
    assert anchor("Vehicle tables (`process`)") == "vehicle-tables-process"


def test_the_readme_stays_a_short_entry_point():
    """The README is where a newcomer starts: under 250 lines (issue 21), the details in
    docs/."""
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) < 250, f"README.md has {len(lines)} lines: move details to docs/"
