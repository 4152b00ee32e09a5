"""The folder tree is the architecture: every import of a hexjax module points down a layer.

Bottom-up: `errors`/`_version` · `runtime` · `mechanism`, `moo` · `planning`, `control`, `viz`
· `identification`, `mjx` · `files` · `config` · `jobs` · `cli`; the package's `__init__` and
`__main__` on top. A layer imports only the layers listed for it below (its own included), read
from every module's `import` statements (those inside functions too), so an arrow back up fails
here.
"""

import ast
import importlib
import inspect
from pathlib import Path

import pytest

from tests.helpers import ROOT

PACKAGE = ROOT / "hexjax"
LIBRARY = {
    "base",
    "runtime",
    "mechanism",
    "moo",
    "planning",
    "control",
    "identification",
    "viz",
    "mjx",
}
ALLOWED = {
    "base": {"base"},
    "runtime": {"base", "runtime"},
    "mechanism": {"base", "runtime", "mechanism"},
    "moo": {"base", "runtime", "moo"},
    "planning": {"base", "runtime", "mechanism", "moo", "planning"},
    "control": {"base", "runtime", "mechanism", "control"},
    "identification": LIBRARY - {"viz", "mjx"},  # over planning (its spline) and control
    "viz": {"base", "runtime", "mechanism", "viz"},
    "mjx": {"base", "runtime", "mechanism", "control", "mjx"},
    "files": LIBRARY | {"files"},
    "config": LIBRARY | {"files", "config"},
    "jobs": LIBRARY | {"files", "config", "jobs"},
    "cli": LIBRARY | {"files", "config", "jobs", "cli"},
    "top": LIBRARY | {"files", "config", "jobs", "cli", "top"},
}
BASE = {"errors", "_version"}


def layer(module: str) -> str:
    """The layer of a dotted hexjax module name (`hexjax.moo.swarm` → "moo")."""
    parts = module.split(".")
    if len(parts) == 1 or parts[1] in ("__init__", "__main__"):
        return "top"
    if parts[1] in BASE:
        return "base"
    if parts[1] in ALLOWED:
        return parts[1]
    raise AssertionError(f"{module}: in no layer; add it to ALLOWED in tests/test_layers.py")


def imported(path: Path) -> list[tuple[int, str]]:
    """(line, hexjax module) of every import in a file; `from hexjax.x import y` names `x.y`
    where `y` is a module of its own, so `from hexjax import cli` counts as `cli`."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names if a.name.startswith("hexjax")]
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("hexjax"):
            for alias in node.names:
                name = f"{node.module}.{alias.name}"
                as_path = ROOT.joinpath(*name.split("."))
                is_module = as_path.with_suffix(".py").exists() or as_path.is_dir()
                found.append((node.lineno, name if is_module else node.module))
    return found


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = sorted(PACKAGE.rglob("*.py"))


def arrows_up(path: Path, module: str) -> list[str]:
    """Each import of `path` (the file of `module`) pointing to a layer its own may not import."""
    own = layer(module)
    return [
        f"{module}:{line}: {own} imports {target} ({layer(target)})"
        for line, target in imported(path)
        if layer(target) not in ALLOWED[own]
    ]


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_point_down(path):
    assert arrows_up(path, module_name(path)) == []


def test_every_layer_is_a_folder_with_its_api():
    """Each layer but the base and the top is a subpackage with an `__init__` (its public API)."""
    folders = {p.name for p in PACKAGE.iterdir() if p.is_dir() and p.name != "__pycache__"}
    assert folders == set(ALLOWED) - {"base", "top"}
    assert all((PACKAGE / name / "__init__.py").exists() for name in folders)
    flat = {p.stem for p in PACKAGE.glob("*.py")}
    assert flat == BASE | {"__init__", "__main__"}


def test_an_arrow_up_is_caught(tmp_path):
    """The check sees an import back up, inside a function too, and `from hexjax import x`."""
    module = PACKAGE / "moo" / "mopso.py"
    up = [
        "def _up():",
        "    from hexjax import config",
        "    from hexjax.mechanism import kinematics",
    ]
    text = module.read_text() + "\n\n" + "\n".join(up) + "\n"
    copy = tmp_path / "mopso.py"
    copy.write_text(text)
    found = arrows_up(copy, "hexjax.moo.mopso")
    assert [a.split(": ", 1)[1] for a in found] == [
        "moo imports hexjax.config (config)",
        "moo imports hexjax.mechanism.kinematics (mechanism)",
    ]


@pytest.mark.parametrize("folder", sorted(set(ALLOWED) - {"base", "top"}))
def test_no_reexport_hides_a_module(folder):
    """A name an `__init__` re-exports never shadows a module of its package, so
    `from hexjax.control import closed_loop` is the module whichever was imported first."""
    package = importlib.import_module(f"hexjax.{folder}")
    for path in sorted((PACKAGE / folder).glob("*.py")):
        if path.stem != "__init__":
            importlib.import_module(f"hexjax.{folder}.{path.stem}")
            assert inspect.ismodule(getattr(package, path.stem)), f"hexjax.{folder}.{path.stem}"
