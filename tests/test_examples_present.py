"""The core modules keep runnable examples in their docstrings.

pytest runs every docstring example of shared/, services/ and sim_bridge/ (``--doctest-modules`` in
pyproject.toml); this test only makes sure the modules that document themselves by example still do, so that
deleting the examples cannot pass silently.
"""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = [
    "shared.bodies", "shared.vocabulary", "shared.gesture_code", "shared.args",
    "services.classify.features", "services.classify.classifier", "services.classify.synthetic",
    "services.classify.trace_io", "services.classify.calibrate",
    "services.dance.shapes", "services.dance.controller", "services.dance.approach", "services.dance.frames",
    "services.dance.unicycle",
    "services.decode.decoder",
    "services.detect.postprocess", "services.detect.share", "services.detect.dataset_io", "services.detect.metrics",
    "services.detect.tools",
    "services.plan.costmap", "services.plan.astar", "services.plan.dwa", "services.plan.follow",
    "services.plan.navigate", "services.plan.behaviour", "services.plan.cli", "services.plan.square_up",
    "services.pose.vocabulary", "services.pose.skeleton", "services.pose.reader", "services.pose.service",
    "services.track.kalman", "services.track.segment", "services.track.depth", "services.track.ground",
    "sim_bridge.faces", "sim_bridge.humans", "sim_bridge.static", "sim_bridge.scenario", "sim_bridge.world",
    "sim_bridge.render", "sim_bridge.bridge", "sim_bridge.topview", "sim_bridge.dataset",
    "sim_bridge.mission.scenario", "sim_bridge.mission.judge", "sim_bridge.mission.walks",
    "sim_bridge.mission.stop_timing",
]


@pytest.mark.parametrize("name", MODULES)
def test_module_has_examples(name):
    module = importlib.import_module(name)
    examples = sum(len(t.examples) for t in doctest.DocTestFinder().find(module))
    assert examples > 0, f"{name} lost its docstring examples"
