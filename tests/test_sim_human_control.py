"""Ordering a simulated human about (how `waggle demo` plays the human)."""

import math

import pytest

from shared import keys
from shared.messages import HumanControl, encode
from shared.service import InProcessBus
from sim_bridge.bridge import TRUTH_DOMAIN, Bridge, CoreParams, SimCore
from sim_bridge.world import World

SCENARIO = {
    "robots": [{"name": "package", "kind": "package", "pose": [2, 3, 0]}],
    "humans": [{"name": "alice", "pose": [6, 3, 180], "body": "neutral"}],
}


def test_command_human_walks_turns_and_poses():
    w = World.from_scenario(SCENARIO, seed=1)
    w.step(1.0)
    w.command_human("alice", body="stop", x=6.0, y=5.0, heading=0.0, walk_speed_m_s=1.0)
    w.step(6.0)
    x, y, heading = w.true_pose("alice")
    assert (x, y) == pytest.approx((6.0, 5.0), abs=0.02)
    assert heading == pytest.approx(0.0, abs=0.02)
    lm = w.human_landmarks("alice")
    assert lm[15, 2] > lm[0, 2] and lm[16, 2] > lm[0, 2]  # both wrists above the nose: arms raised
    with pytest.raises(ValueError, match="no human"):
        w.command_human("bob", body="stop")
    with pytest.raises(ValueError, match="unknown pose"):
        w.command_human("alice", body="moonwalk")


def test_bridge_applies_orders_from_the_truth_domain_and_counts_bad_ones():
    w = World.from_scenario(SCENARIO, seed=1)
    core = SimCore(w, CoreParams(cameras=False))  # (orders only: no need to render)
    bus_robot, bus_truth = InProcessBus(), InProcessBus()
    bridge = Bridge(core, {"package": bus_robot.transport(), TRUTH_DOMAIN: bus_truth.transport()}, rate=0)
    judge = bus_truth.transport()
    judge.publish(keys.sim_human_control("alice"),
                  encode(HumanControl(human="alice", x=6.0, y=4.0, walk_speed_m_s=1.0)))
    judge.publish(keys.sim_human_control("alice"), encode(HumanControl(human="nobody", body="stop")))
    judge.publish(keys.sim_human_control("alice"), b"\x01junk")
    bridge.run(duration_s=3.0)
    x, y, _ = w.true_pose("alice")
    assert math.hypot(x - 6.0, y - 4.0) < 0.05
    assert bridge.human_order_rejects["bad HumanControl"] == 2
    bridge.close()
