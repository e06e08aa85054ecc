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
