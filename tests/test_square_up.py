"""The package robot's "square up to the messenger" machine (services.plan.square_up), on its own.

The closed loop with the behaviour (it really turns to face the messenger)
is in test_plan_behaviour.py; here the machine's states are stepped directly.
"""

from __future__ import annotations

import math

import pytest

from services.plan.behaviour import Behaviour, BehaviourParams
from services.plan.dwa import DWAState
from services.plan.square_up import SquareUp
from tests.test_plan_behaviour import Loop, behaviour_at

TOL = math.radians(1.0)
AT = (3.0, 0.0)  # [m] map frame: where the messenger stopped


def machine() -> SquareUp:
    return SquareUp(tolerance_rad=TOL, near_m=4.0, moved_m=1.0, moving_speed_m_s=0.03)


def arrived() -> SquareUp:
    """A machine that saw the messenger drive up (it is about to draw)."""
    s = machine()
    s.saw(AT, speed_m_s=0.2)
    assert s.moved
    return s



def test_behaviour_builds_it_from_its_params():
    p = BehaviourParams()
    s = Behaviour(params=p)._square_up
    assert (s.tolerance_rad, s.near_m, s.moved_m, s.moving_speed_m_s) == (
        p.head_on_tolerance_rad, p.head_on_range_m, p.head_on_moved_m, p.gesture_speed_m_s)


def test_nothing_to_do_until_the_messenger_moved():
    s = machine()
    step = s.step(math.radians(8.0), 2.5, 0.0, AT)  # at rest in front of it, but it never moved
    assert step.tolerance_rad is None and not s.squaring and step.notes == ()


@pytest.mark.parametrize("bearing_deg", [8.0, -8.0])
def test_squares_up_to_a_messenger_at_rest_off_head_on(bearing_deg):
    s = arrived()
    step = s.step(math.radians(bearing_deg), 2.5, 0.0, AT)
    # the behaviour turns towards the bearing's sign until it is within the tight tolerance
    assert step.tolerance_rad == TOL and s.squaring and not s.squared_up
    assert step.notes[0].startswith("squaring up to the messenger at rest 2.50 m away")
    assert f"{bearing_deg:+.1f} deg off" in step.notes[0]
    again = s.step(math.radians(bearing_deg / 2), 2.5, 0.0, AT)
    assert again.tolerance_rad == TOL and again.notes == ()  # still squaring: noted once


@pytest.mark.parametrize("bearing_deg", [8.0, -8.0])
def test_the_behaviour_turns_towards_it_until_aligned(bearing_deg):
    start = DWAState(2.0, 5.0, 0.0)
    loop = Loop(behaviour_at(start), start)
    rest = (4.5, 5.0 + 2.5 * math.tan(math.radians(bearing_deg)))  # within view, not head-on
    for i in range(40):  # the messenger drives up...
        loop.step([("messenger", rest[0] + 2.0 - i * 0.05, rest[1], -1.0, 0.0)])
    turns = [loop.step([("messenger", *rest, 0.0, 0.0)]).cmd.angular for _ in range(120)]  # ...and stops
    moving = [w for w in turns if w != 0.0]
    assert moving and all(math.copysign(1.0, w) == math.copysign(1.0, bearing_deg) for w in moving)
    assert loop.b._square_up.squared_up and turns[-1] == 0.0


def test_reaches_the_aligned_state_within_tolerance():
    s = arrived()
    s.step(math.radians(5.0), 2.5, 0.0, AT)
    step = s.step(0.5 * TOL, 2.5, 0.0, AT)
    assert s.squared_up and not s.squaring and s.squared_at == AT
    assert step.tolerance_rad == TOL and step.detail == "facing the messenger head-on (+0.5 deg)"
    assert step.notes == (step.detail,)
    # squared up: only kept in view from now on, even off head-on, for the rest of this gesture
    assert s.step(math.radians(6.0), 2.5, 0.0, AT).tolerance_rad is None
    s.saw((3.2, 0.2), speed_m_s=0.1)  # the gesture moves it about, near where it was squared up to
    assert s.squared_up and s.step(math.radians(6.0), 2.5, 0.0, AT).tolerance_rad is None


def test_aligned_at_once_when_already_head_on():
    s = arrived()
    step = s.step(-0.5 * TOL, 2.5, 0.0, AT)
    assert s.squared_up and [n.split(",")[0] for n in step.notes] == [
        "squaring up to the messenger at rest 2.50 m away", "facing the messenger head-on (-0.5 deg)"]


def test_gives_up_when_the_messenger_sets_off_first():
    s = arrived()
    s.step(math.radians(5.0), 2.5, 0.0, AT)
    step = s.step(math.radians(4.0), 2.5, 0.1, AT)  # it starts drawing before this robot faced it
    assert step.tolerance_rad is None and step.notes == ("the messenger set off +4.0 deg off head-on",)
    assert not s.squaring and s.squared_up and s.squared_at == AT  # keeps still for the gesture


def test_a_far_messenger_is_not_about_to_draw():
    s = arrived()
    assert s.step(math.radians(8.0), 4.5, 0.0, AT).tolerance_rad is None and not s.squaring


def test_a_moving_messenger_is_only_kept_in_view():
    s = arrived()
    assert s.step(math.radians(8.0), 2.5, 0.2, AT).tolerance_rad is None and not s.squaring


def test_squares_up_again_after_it_went_somewhere_else():
    s = arrived()
    s.step(0.0, 2.5, 0.0, AT)
    assert s.squared_up
    s.saw((AT[0] + 0.5, AT[1] - 1.2), speed_m_s=0.5)  # farther than a gesture reaches
    assert not s.squared_up and s.moved
    assert s.step(math.radians(8.0), 2.0, 0.0, (3.5, -1.2)).tolerance_rad == TOL


def test_a_read_gesture_resets_it():
    s = arrived()
    s.step(0.0, 2.5, 0.0, AT)
    s.reset()
    assert not (s.moved or s.squaring or s.squared_up)
    assert s.step(math.radians(8.0), 2.5, 0.0, AT).tolerance_rad is None  # waits for it to move again
    s.saw(AT, speed_m_s=0.2)
    assert s.step(math.radians(8.0), 2.5, 0.0, AT).tolerance_rad == TOL
