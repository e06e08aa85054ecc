"""The runnable examples in sim_bridge's module docstrings (testpaths does not collect sim_bridge/)."""

from __future__ import annotations

import pytest

from tests.examples import assert_examples_pass

MODULES = ["faces", "humans", "static", "scenario", "world", "render", "bridge", "topview", "dataset",
           "mission.scenario", "mission.judge", "mission.walks"]


@pytest.mark.parametrize("name", MODULES)
def test_module_examples(name):
    assert_examples_pass(f"sim_bridge.{name}")
