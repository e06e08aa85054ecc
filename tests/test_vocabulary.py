"""Every stage handles every shape of the vocabulary (shared.vocabulary), and nothing outside it.

A shape added to ``shared.vocabulary.VOCABULARY`` must be drawn by the dance,
modelled by the classifier, acted on by the package robot's behaviour and
asked for by a pose of the pose vocabulary; each test below walks the
vocabulary and fails for the stage that was forgotten.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.classify.classifier import PaperParams, RobustParams, classify, load_config
from services.classify.synthetic import NoiseModel, synth_trace
from services.dance import shapes
from services.dance.controller import DanceController
from services.dance.unicycle import Unicycle
from services.plan.behaviour import FOLLOW_HUMAN, FOLLOW_MESSENGER, RECEIVING, Behaviour
from services.pose.vocabulary import all_poses
from shared import vocabulary
from shared.messages import Classification, HumanCommand
from shared.vocabulary import MEANING_OF_SHAPE, SHAPE_FOR_COMMAND, SHAPES, VOCABULARY

#: The state the package robot enters for each meaning (its docstring's table).
STATE_FOR_MEANING = {
    vocabulary.MEANS_GO_TO_GOAL: RECEIVING,
    vocabulary.MEANS_FOLLOW_MESSENGER: FOLLOW_MESSENGER,
    vocabulary.MEANS_FOLLOW_HUMAN: FOLLOW_HUMAN,
}


def test_vocabulary_is_consistent():
    assert len(set(SHAPES)) == len(SHAPES) and vocabulary.UNKNOWN not in SHAPES
    assert vocabulary.CLASSIFIER_OUTPUTS == SHAPES + (vocabulary.UNKNOWN,)
    for word in VOCABULARY:
        assert word.meaning in vocabulary.MEANINGS, word
        assert word.command in vocabulary.HUMAN_COMMANDS, word
    assert len(SHAPE_FOR_COMMAND) == len(VOCABULARY)  # one command per shape, none shared
    assert set(STATE_FOR_MEANING) == set(vocabulary.MEANINGS)



@pytest.mark.parametrize("shape", SHAPES)
def test_dance_draws_it(shape):
    plan = shapes.plan_shape(shape, 0.0, 0.1)
    assert plan.shape == shape and plan.gesture_duration_s > 0
    assert any(s.kind in ("line", "arc") for s in plan.segments)
    ctl, sim = DanceController(plan), Unicycle()
    xy = [(sim.x, sim.y)]
    while not ctl.done and sim.t < 120:
        cmd, _ = ctl.step(sim.odometry(), sim.t)
        sim.step(cmd, 1.0 / 30.0)
        xy.append((sim.x, sim.y))
    path = np.asarray(xy)
    assert ctl.done
    length = float(np.sum(np.hypot(*np.diff(path, axis=0).T)))
    assert length > 1.0, f"{shape}: drew a path of only {length:.2f} m"  # the smallest shape, a 0.2 m circle: 1.26 m
    assert math.dist(path[0], path[-1]) < 0.1  # a closed shape ends where it began


def test_dance_refuses_a_shape_outside_the_vocabulary():
    with pytest.raises(ValueError, match="'hexagon'"):
        shapes.plan_shape("hexagon", 0.0, 0.1)


def test_dance_refuses_a_vocabulary_shape_it_cannot_draw(monkeypatch):
    # A shape added to the vocabulary but not to plan_shape: refused, never drawn as another shape.
    monkeypatch.setattr(shapes, "SHAPES", SHAPES + ("hexagon",))
    with pytest.raises(ValueError, match="no drawing for shape 'hexagon'"):
        shapes.plan_shape("hexagon", 0.0, 0.1)


@pytest.mark.parametrize("shape", SHAPES)
def test_classifier_models_it(shape):
    assert shape in load_config().robust.classes  # the calibrated models
    assert shape in RobustParams().classes  # the uncalibrated fallback
    assert shape in PaperParams().bands  # the paper's extent bands
    trace = synth_trace(shape, np.random.default_rng(0), noise=NoiseModel.off(),
                        rotation_rad=0.0)
    assert classify(trace.t, trace.x, trace.y).shape == shape


def test_classifier_models_nothing_else():
    assert set(load_config().robust.classes) <= set(SHAPES)
    assert set(PaperParams().bands) <= set(SHAPES)


@pytest.mark.parametrize("shape", SHAPES)
def test_behaviour_acts_on_it(shape):
    b = Behaviour()
    assert b.on_classification(Classification(shape=shape, confidence=0.9), 0.0)
    assert b.state == STATE_FOR_MEANING[MEANING_OF_SHAPE[shape]]


@pytest.mark.parametrize("word", VOCABULARY, ids=lambda w: w.shape)
def test_a_pose_asks_for_it(word):
    poses = [name for name, pose in all_poses().items() if pose.command == word.command]
    assert poses, f"no pose of services.pose.vocabulary gives {word.command!r} (for a {word.shape})"
    HumanCommand(command=word.command, confidence=0.9).validate()
    assert SHAPE_FOR_COMMAND[word.command] == word.shape


def test_every_pose_command_is_a_human_command():
    assert {pose.command for pose in all_poses().values()} <= set(vocabulary.HUMAN_COMMANDS)


@pytest.mark.parametrize("shape", vocabulary.CLASSIFIER_OUTPUTS)
def test_messages_carry_it(shape):
    Classification(shape=shape).validate()
