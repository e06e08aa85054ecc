"""Coordinates of any sign on every command line (shared.args.ArgumentParser)."""

from __future__ import annotations

import argparse

import pytest

from shared.args import ArgumentParser
from shared.service import pose_arg, service_parser


@pytest.mark.parametrize("text", ["-0.85,4.02,3.11", "-12,-23.5", "-3", "-.5", "-1e3,2", "-0.5, 2"])
def test_negative_values_are_values(text):
    p = ArgumentParser()
    p.add_argument("--at")
    p.add_argument("--verbose", action="store_true")
    assert p.parse_args(["--at", text, "--verbose"]).at == text


def test_plain_argparse_still_fails_so_the_hook_matters():
    # if this starts passing, argparse itself learned it and shared.args may go
    p = argparse.ArgumentParser()
    p.add_argument("--at")
    with pytest.raises(SystemExit):
        p.parse_args(["--at", "-0.85,4.02,3.11"])


def test_options_are_still_options():
    p = ArgumentParser()
    p.add_argument("--at")
    p.add_argument("-v", action="store_true")
    with pytest.raises(SystemExit):
        p.parse_args(["--at", "-v"])  # "-v" is an option, so --at has no value


def test_service_parser_takes_a_negative_pose():
    p = service_parser("x", "test")
    p.add_argument("--pose", type=pose_arg)
    assert p.parse_args(["--pose", "-0.85,4.02,3.11"]).pose == (-0.85, 4.02, 3.11)


def test_every_command_line_parser_is_the_one_that_takes_negative_values():
    """No module of the project builds a plain argparse parser (it would read ``--to -12,-23.5`` as an option)."""
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    plain = []
    for path in sorted(p for top in ("shared", "services", "sim_bridge") for p in (root / top).rglob("*.py")):
        if path == root / "shared" / "args.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                    and node.func.attr == "ArgumentParser" and isinstance(node.func.value, ast.Name)
                    and node.func.value.id == "argparse"):
                plain.append(f"{path.relative_to(root)}:{node.lineno}")
    assert plain == [], "use shared.args.ArgumentParser: " + ", ".join(plain)
