"""Every third-party module the code imports is declared in pyproject.toml.

A package that happens to be on the developer's machine (or arrives as somebody else's dependency)
hides a missing declaration until a fresh machine fails; issue 8 found ``jsonschema`` that way.
Runtime packages (``model``, ``monitor``, ``replay``) may import only ``[project] dependencies``,
and an optional extra other than ``test`` (``cluster``: dask.distributed) only inside a function, so
that the package imports without it and the command that needs it can say which extra to install;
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


def _declared() -> tuple[set[str], set[str], set[str]]:
    """(runtime dependencies, those plus the test extra, the other optional extras)."""
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    runtime = _requirement_names(project["dependencies"])
    extras = project["optional-dependencies"]
    test = runtime | _requirement_names(extras["test"])
    optional = set().union(*(_requirement_names(reqs) for name, reqs in extras.items() if name != "test"))
    return runtime, test, optional


def _imported_top_levels(path: Path, *, module_level: bool = False) -> set[str]:
    """Third-party top-level modules ``path`` imports; ``module_level``: only the imports that run
    when the module is imported (outside every function)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    names = set()
    for node in _module_level_nodes(tree) if module_level else ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    siblings = {p.stem for p in path.parent.glob("*.py")}   # bench/_timing, tests' helpers
    # a test may run a benchmark's own code (tests/test_fleet_throughput.py: bench/bench_fleet.py)
    benches = {p.stem for p in (REPO / "bench").glob("*.py")} if path.parent.name == "tests" else set()
    return names - set(sys.stdlib_module_names) - LOCAL_PACKAGES - siblings - benches - {"__future__"}


def _module_level_nodes(tree: ast.AST):
    """Every node outside a function body (class bodies, ``if`` and ``try`` blocks included)."""
    stack = [tree]
    while stack:
        node = stack.pop()
        yield node
        stack.extend(child for child in ast.iter_child_nodes(node)
                     if not isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)))


def _third_party_imports(folders: list[str], *, module_level: bool = False) -> dict[str, list[str]]:
    found: dict[str, list[str]] = {}
    for folder in folders:
        for path in sorted((REPO / folder).rglob("*.py")):
            for name in _imported_top_levels(path, module_level=module_level):
                found.setdefault(name, []).append(str(path.relative_to(REPO)))
    return found


@pytest.mark.parametrize(("folders", "which"), [
    (["model", "monitor", "replay"], "runtime"),
    (["tests", "bench", "tools"], "test"),
])
def test_every_import_is_declared(folders, which):
    runtime, test, optional = _declared()
    declared = runtime | optional if which == "runtime" else test
    distributions = importlib.metadata.packages_distributions()
    missing = []
    for module, files in sorted(_third_party_imports(folders).items()):
        dists = {_canonical(d) for d in distributions.get(module, [])}
        if not dists & declared:
            missing.append(f"{module} (distribution {sorted(dists) or 'not installed'}, imported by {files[0]})")
    assert not missing, f"imported but not declared in pyproject.toml's {which} dependencies: {missing}"


def test_runtime_imports_an_optional_extra_only_inside_a_function():
    """``import replay.cluster`` works without dask: the extra is imported where it is used."""
    runtime, _test, optional = _declared()
    distributions = importlib.metadata.packages_distributions()
    eager = []
    for module, files in sorted(_third_party_imports(["model", "monitor", "replay"], module_level=True).items()):
        dists = {_canonical(d) for d in distributions.get(module, [])}
        if dists & optional and not dists & runtime:
            eager.append(f"{module} ({files[0]})")
    assert not eager, f"optional extras imported at module level by runtime code: {eager}"


def test_the_check_sees_an_undeclared_import(tmp_path):
    """The scan itself finds a third-party import and ignores stdlib, local and sibling modules."""
    (tmp_path / "helper.py").write_text("")
    probe = tmp_path / "probe.py"
    probe.write_text("import os\nimport jsonschema.validators\nfrom model import tmm\nimport helper\n"
                     "from . import x\n")
    assert _imported_top_levels(probe) == {"jsonschema"}
    lazy = tmp_path / "lazy.py"
    lazy.write_text("import numpy\ntry:\n    import scipy\nexcept ImportError:\n    pass\n"
                    "def f():\n    import distributed\n")
    assert _imported_top_levels(lazy, module_level=True) == {"numpy", "scipy"}
    assert _imported_top_levels(lazy) == {"numpy", "scipy", "distributed"}
