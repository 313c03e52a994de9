"""Every third-party module the code imports is declared in pyproject.toml.

A package that happens to be on the developer's machine (or arrives as somebody else's dependency)
hides a missing declaration until a fresh machine fails; issue 8 found ``jsonschema`` that way.
Runtime packages (``model``, ``monitor``, ``replay``) may import only ``[project] dependencies``;
tests and benchmarks may also import the ``test`` extra.
"""

from __future__ import annotations

import ast
import importlib.metadata
import re
import sys
import tomllib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
LOCAL_PACKAGES = {"model", "monitor", "replay", "tests"}


def _canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _requirement_names(requirements: list[str]) -> set[str]:
    return {_canonical(re.match(r"[A-Za-z0-9._-]+", r.strip()).group(0)) for r in requirements}


def _declared() -> tuple[set[str], set[str]]:
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    runtime = _requirement_names(project["dependencies"])
    test = runtime | _requirement_names(project["optional-dependencies"]["test"])
    return runtime, test


def _imported_top_levels(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    siblings = {p.stem for p in path.parent.glob("*.py")}   # bench/_timing, tests' helpers
    return names - set(sys.stdlib_module_names) - LOCAL_PACKAGES - siblings - {"__future__"}


def _third_party_imports(folders: list[str]) -> dict[str, list[str]]:
    found: dict[str, list[str]] = {}
    for folder in folders:
        for path in sorted((REPO / folder).rglob("*.py")):
            for name in _imported_top_levels(path):
                found.setdefault(name, []).append(str(path.relative_to(REPO)))
    return found


@pytest.mark.parametrize(("folders", "which"), [
    (["model", "monitor", "replay"], "runtime"),
    (["tests", "bench", "tools"], "test"),
])
def test_every_import_is_declared(folders, which):
    runtime, test = _declared()
    declared = runtime if which == "runtime" else test
    distributions = importlib.metadata.packages_distributions()
    missing = []
    for module, files in sorted(_third_party_imports(folders).items()):
        dists = {_canonical(d) for d in distributions.get(module, [])}
        if not dists & declared:
            missing.append(f"{module} (distribution {sorted(dists) or 'not installed'}, imported by {files[0]})")
    assert not missing, f"imported but not declared in pyproject.toml's {which} dependencies: {missing}"


def test_the_check_sees_an_undeclared_import(tmp_path):
    """The scan itself finds a third-party import and ignores stdlib, local and sibling modules."""
    (tmp_path / "helper.py").write_text("")
    probe = tmp_path / "probe.py"
    probe.write_text("import os\nimport jsonschema.validators\nfrom model import tmm\nimport helper\n"
                     "from . import x\n")
    assert _imported_top_levels(probe) == {"jsonschema"}
