"""The runnable examples in sim_bridge's module docstrings (testpaths does not collect sim_bridge/)."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = ["faces", "humans", "static", "scenario", "world", "render", "bridge", "topview", "dataset", "demo"]


@pytest.mark.parametrize("name", MODULES)
def test_module_examples(name):
    module = importlib.import_module(f"sim_bridge.{name}")
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0, f"sim_bridge.{name} has no examples"
    assert result.failed == 0
