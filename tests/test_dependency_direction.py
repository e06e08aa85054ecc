"""Dependencies point one way: the simulator may use the services, a service never uses the simulator.

A robot runs the packages under ``services/`` (and ``shared/``) without ``sim_bridge``; anything that needs
the simulator (rendered datasets, sim checks) lives beside it. The check walks the source with ``ast``, so it
also sees imports inside functions, which run only on some paths. (``waggle``'s command tables in
shared/cli.py and shared/bench.py name simulator commands as strings, imported only when that command runs.)

The testbed the robots plan on is a map file (shared/maps_data, package data); tests/test_sim_export_map.py
checks it still equals what ``sim_bridge.export_map`` builds from the simulator's geometry.
"""

from __future__ import annotations

import ast
import fnmatch
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN = "sim_bridge"


def _is_dynamic_import(node: ast.AST) -> bool:
    if not (isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)):
        return False
    func = node.func
    name = func.attr if isinstance(func, ast.Attribute) else func.id if isinstance(func, ast.Name) else ""
    return name in ("import_module", "__import__")


def forbidden_imports(path: Path, root: Path = ROOT, package: str = FORBIDDEN) -> list[str]:
    """``"FILE:LINE: imports NAME"`` (FILE relative to ``root``) for every import of ``package`` or a
    submodule anywhere in ``path``, in line order."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        elif _is_dynamic_import(node):  # importlib.import_module("...") / __import__("...")
            names = [node.args[0].value]
        else:
            continue
        for name in names:
            if name == package or name.startswith(package + "."):
                found.append((node.lineno, f"{path.relative_to(root)}:{node.lineno}: imports {name}"))
    return [text for _, text in sorted(found)]


def test_the_checker_sees_imports_at_module_level_and_inside_functions(tmp_path):
    src = tmp_path / "m.py"
    src.write_text("import os\nimport sim_bridge.world as w\n\ndef f():\n    from sim_bridge import render\n"
                   "    from sim_bridgeish import x\n    from . import sim_bridge\n"
                   "    importlib.import_module('sim_bridge.demo')\n")
    assert forbidden_imports(src, tmp_path) == ["m.py:2: imports sim_bridge.world", "m.py:5: imports sim_bridge",
                                      "m.py:8: imports sim_bridge.demo"]


@pytest.mark.parametrize("package, at_least", [("services", 20), ("shared", 10)])
def test_no_service_or_shared_module_imports_the_simulator(package, at_least):
    files = sorted((ROOT / package).rglob("*.py"))
    assert len(files) >= at_least  # the walk really found the package's modules
    offenders = [line for path in files for line in forbidden_imports(path)]
    assert offenders == [], f"{package}/ must not import sim_bridge:\n" + "\n".join(offenders)


def test_the_testbed_map_files_ship_as_package_data():
    """``--map testbed`` reads shared/maps_data/ at run time, so an installed waggle must carry it."""
    from setuptools import find_namespace_packages

    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]
    find = config["packages"]["find"]
    assert find.get("namespaces", True)  # maps_data has no __init__.py: only a namespace search finds it
    assert "shared.maps_data" in find_namespace_packages(str(ROOT), include=find["include"])
    patterns = config["package-data"].get("*", []) + config["package-data"].get("shared.maps_data", [])
    shipped = sorted(p.name for p in (ROOT / "shared" / "maps_data").iterdir() if p.is_file())
    assert {"testbed.yaml", "testbed.pgm"} <= set(shipped)
    assert [n for n in shipped if not any(fnmatch.fnmatch(n, pat) for pat in patterns)] == []


def test_every_command_and_benchmark_names_a_module_with_main():
    """The modules moved next to the simulator are where ``waggle <command>`` and ``waggle bench`` look."""
    from shared.bench import BENCHMARKS
    from shared.cli import COMMANDS

    for name, (module, _help) in {**COMMANDS, **{f"bench {k}": v for k, v in BENCHMARKS.items()}}.items():
        path = ROOT.joinpath(*module.split(".")).with_suffix(".py")
        assert path.is_file(), f"{name}: {module} has no file {path.relative_to(ROOT)}"
        tree = ast.parse(path.read_text(encoding="utf-8"))
        assert any(isinstance(n, ast.FunctionDef) and n.name == "main" for n in tree.body), f"{name}: no main()"
