"""The behaviour and planners in closed loop with the simulator's in-process World (pymunk physics).

The robot only knows what a real one would: wheel odometry from the World
and the start pose; people are reported by a perfect tracker (their true
positions as TrackEstimates), so these tests isolate planning and control
from detection. Collisions are the World's own physics contacts.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from services.plan.behaviour import Behaviour, BehaviourParams
from shared.camera import map_to_robot
from shared.maps import load_map, load_testbed_map
from shared.messages import Goal, HumanCommand, TrackEstimate, decode, encode
from sim_bridge import world as world_mod
from sim_bridge.world import World

PERFECT_ODOMETRY = {"scale_error": 0.0, "heading_drift_deg_per_m": 0.0, "turn_scale_error": 0.0, "slip_std": 0.0,
                    "noise_dist_m_per_sqrt_m": 0.0, "noise_yaw_deg_per_sqrt_m": 0.0, "noise_yaw_deg_per_sqrt_rad": 0.0}
CONTROL_DT = 0.1  # [s] 10 Hz, as the plan service runs


class SimLoop:
    def __init__(self, world, behaviour: Behaviour, robot: str = "package"):
        self.w, self.b, self.robot = world, behaviour, robot
        self.collisions = []
        self.last = None

    def tracks(self):
        """Every other robot and every human, as a perfect tracker would report them."""
        x, y, yaw = self.w.true_pose(self.robot)
        others = [(n, self.w.robot_spec(n).label) for n in self.w.robot_names if n != self.robot]
        for name, label in others + [(n, "person") for n in self.w.human_names]:
            hx, hy, _ = self.w.true_pose(name)
            rx, ry = map_to_robot(np.array([hx]), np.array([hy]), x, y, yaw)
            yield TrackEstimate(label=label, x=float(rx[0]), y=float(ry[0]), map_x=hx, map_y=hy,
                                range_m=float(math.hypot(rx[0], ry[0])), stamp=self.w.time)

    def control(self):
        """One control tick: sensors -> behaviour -> command to the World."""
        now = self.w.time
        odom = decode(encode(self.w.odometry(self.robot)), type(self.w.odometry(self.robot)))
        self.b.on_odometry(odom, now)
        for track in self.tracks():
            self.b.on_track(track, now)
        out = self.b.tick(now)
        cmd = out.cmd
        if out.in_control:  # as the service publishes (see Decision); otherwise the base times out by itself
            assert self.w.set_cmd_vel(self.robot, cmd.linear, cmd.angular, stamp=cmd.stamp, emergency=cmd.emergency)
        self.last = out
        return out

    def run(self, seconds: float, until=None):
        t_end = self.w.time + seconds
        while self.w.time < t_end - 1e-9:
            out = self.control()
            if until is not None and until(out):
                return out
            self.w.step(CONTROL_DT)
            self.collisions += self.w.pop_collisions(self.robot)
        return self.last


def write_map(tmp_path, grid: np.ndarray, resolution: float = 0.05):
    """A ROS map_server map file from an occupancy grid (row 0 at the bottom)."""
    img = np.where(grid[::-1] != 0, 0, 254).astype(np.uint8)
    cv2.imwrite(str(tmp_path / "m.pgm"), img)
    (tmp_path / "m.yaml").write_text(f"image: m.pgm\nresolution: {resolution}\norigin: [0.0, 0.0, 0]\nnegate: 0\n"
                                     "occupied_thresh: 0.65\nfree_thresh: 0.25\n")
    return tmp_path / "m.yaml"


def corridor_grid(res: float = 0.05) -> np.ndarray:
    """12 m x 6 m: room A | wall with a 0.8 m door | 1.2 m corridor | room B (as in test_plan_dwa)."""
    from tests.test_plan_dwa import corridor_and_doorway

    return corridor_and_doorway().grid


def test_corridor_and_doorway_in_the_simulator(tmp_path):
    path = write_map(tmp_path, corridor_grid())
    scenario = {
        "map": str(path),
        "robots": [{"name": "package", "kind": "package", "pose": [1.0, 1.0, 0], "odometry": PERFECT_ODOMETRY}],
        "humans": [
            {"name": "stander", "pose": [6.5, 3.2, 90], "body": "neutral"},  # in the corridor, near its wall
            {"name": "walker", "pose": [10.2, 0.8, 90], "body": "neutral",
             "script": [{"t": 12.0, "x": 10.2, "y": 2.0}]},  # crosses room B slowly
        ],
    }
    world = World.from_scenario(scenario, seed=3)
    start = world.spawn_pose("package")
    b = Behaviour(load_map(path), BehaviourParams(start_pose=start))
    loop = SimLoop(world, b)
    loop.control()
    assert b.on_goal(Goal(x=11.0, y=5.0), world.time), b.detail
    out = loop.run(70.0, until=lambda o: o.state.state != "going_to_goal")
    x, y, _ = world.true_pose("package")
    assert out.state.state == "idle" and "reached" in out.state.detail, out.state.detail
    assert math.hypot(x - 11.0, y - 5.0) < 0.2
    assert loop.collisions == [], loop.collisions[:3]
    trail = np.array(world.trail("package"))
    assert trail[:, 0].max() > 9.0 and trail[:, 0].min() < 4.0  # it really went through door and corridor


@pytest.mark.parametrize("seed", [1, 3])
def test_testbed_scenario_past_the_messenger_and_a_walking_human(seed):
    # The shipped testbed scenario: the messenger stands 2.5 m ahead, bob walks across the hall near the goal.
    import yaml

    from sim_bridge.scenario import example_path

    scenario = yaml.safe_load(example_path("testbed").read_text())
    scenario["robots"][0]["odometry"] = PERFECT_ODOMETRY
    world = World.from_scenario(scenario, seed=seed)
    b = Behaviour(load_testbed_map(), BehaviourParams(start_pose=world.spawn_pose("package")))
    loop = SimLoop(world, b)
    loop.control()
    assert b.on_goal(Goal(x=12.0, y=4.3), world.time), b.detail
    out = loop.run(60.0, until=lambda o: o.state.state != "going_to_goal")
    x, y, _ = world.true_pose("package")
    assert "reached" in out.state.detail, out.state.detail
    assert math.hypot(x - 12.0, y - 4.3) < 0.15
    assert loop.collisions == [], loop.collisions[:3]


def test_emergency_stop_from_full_speed_within_0_2_s_in_the_simulator():
    world = World.from_scenario({"robots": [{"name": "package", "kind": "package", "pose": [1.0, 3.0, 0],
                                             "odometry": PERFECT_ODOMETRY}]}, seed=5)
    b = Behaviour(load_testbed_map(), BehaviourParams(start_pose=world.spawn_pose("package")))
    loop = SimLoop(world, b)
    loop.control()
    assert b.on_goal(Goal(x=13.5, y=3.0), world.time), b.detail
    v_max = world.robot_spec("package").max_linear_mps

    def full_speed(_out=None) -> bool:
        return world.true_velocity("package")[0] >= v_max - 1e-6

    loop.run(8.0, until=full_speed)
    assert full_speed(), f"never reached full speed: {world.true_velocity('package')}"
    t_stop = world.time
    assert b.on_command(HumanCommand(command="stop", confidence=0.9, human="alice"), t_stop)
    out = loop.control()  # the stop goes out on the very next control output
    assert out.cmd.emergency and out.state.state == "stopped"
    while True:
        world.step()  # one physics step
        v, w = world.true_velocity("package")
        if abs(v) < 1e-6 and abs(w) < 1e-6:
            break
        assert world.time - t_stop < 1.0
    assert world.time - t_stop <= 0.2 + 1e-9, f"stopped after {world.time - t_stop:.3f} s"
    # And it stays stopped.
    loop.run(1.0)
    assert abs(world.true_velocity("package")[0]) < 1e-6 and loop.last.state.state == "stopped"


def test_following_a_walking_human_in_the_simulator():
    # alice walks east along the hall at 0.3 m/s, then turns north-east; the robot follows at its set distance.
    scenario = {
        "robots": [{"name": "package", "kind": "package", "pose": [1.5, 2.5, 0], "odometry": PERFECT_ODOMETRY}],
        "humans": [{"name": "alice", "pose": [3.0, 2.5, 0], "body": "neutral",
                    "script": [{"t": 2.0, "x": 3.0, "y": 2.5}, {"t": 25.0, "x": 9.9, "y": 2.5},
                               {"t": 32.0, "x": 11.8, "y": 3.6}]}],
    }
    world = World.from_scenario(scenario, seed=11)
    b = Behaviour(load_testbed_map(), BehaviourParams(start_pose=world.spawn_pose("package")))
    loop = SimLoop(world, b)
    loop.control()
    assert b.on_command(HumanCommand(command="follow_me", confidence=0.9, human="alice"), world.time)
    set_d = b.params.follow_human.set_distance_m
    errors = []
    while world.time < 34.0:
        loop.control()
        world.step(CONTROL_DT)
        loop.collisions += world.pop_collisions("package")
        if world.time > 8.0:
            (x, y, _), (hx, hy, _) = world.true_pose("package"), world.true_pose("alice")
            errors.append(math.hypot(hx - x, hy - y) - set_d)
    errors = np.abs(errors)
    assert loop.last.state.state == "following_human"
    assert errors.max() <= 0.2, f"max distance error {errors.max():.3f} m"
    assert loop.collisions == []


def test_service_e_stop_through_the_bus_within_0_2_s():
    """The PlanService (not just the state machine) driving the World over the in-process bus.

    A stand-in bridge publishes the World's clock and odometry and applies
    cmd_vel as the simulator bridge would; a human's stop arrives on the bus
    while the robot drives at full speed.
    """
    from services.plan.service import PlanService
    from shared import keys
    from shared.messages import Clock, CmdVel
    from shared.service import InProcessBus

    world = World.from_scenario({"robots": [{"name": "package", "kind": "package", "pose": [1.0, 3.0, 0],
                                             "odometry": PERFECT_ODOMETRY}]}, seed=2)
    bus = InProcessBus()
    svc = PlanService(bus.transport(), "package", load_testbed_map(),
                      BehaviourParams(start_pose=world.spawn_pose("package")), worker="t")
    bridge = bus.transport()
    applied = []

    def on_cmd(_key, payload):
        cmd = decode(payload, CmdVel)
        applied.append((world.time, cmd))
        world.set_cmd_vel("package", cmd.linear, cmd.angular, stamp=cmd.stamp, emergency=cmd.emergency)

    bridge.subscribe(keys.cmd_vel("package"), on_cmd)

    def publish_sensors():
        bridge.publish(keys.clock("package"), encode(Clock(stamp=world.time)))
        bridge.publish(keys.odom("package"), encode(world.odometry("package")))

    publish_sensors()
    bridge.publish(keys.goal("package"), encode(Goal(x=13.5, y=3.0, stamp=world.time)))
    while world.true_velocity("package")[0] < 0.7 - 1e-6:
        publish_sensors()
        svc.step()
        world.step(0.02)  # sensors at 50 Hz; the service ticks at its 10 Hz of sim time
        assert world.time < 10.0, "never reached full speed"
    t_stop = world.time
    bridge.publish(keys.human_command("package"), encode(HumanCommand(command="stop", confidence=0.9, stamp=t_stop)))
    publish_sensors()
    svc.step()
    assert applied[-1][1].emergency and applied[-1][0] == t_stop  # sent in the same step, not at the next tick
    while abs(world.true_velocity("package")[0]) > 1e-6:
        world.step()
        assert world.time - t_stop < 1.0
    assert world.time - t_stop <= 0.2 + 1e-9
    svc.close()


def test_depot_map_between_the_shelves():
    """The team's real map (Nav2 depot): down the aisle between two rows of shelves, then across the hall."""
    import yaml

    from services.plan.bench import default_map_path
    from sim_bridge.scenario import example_path

    depot = default_map_path()
    if depot is None:
        pytest.skip("team map depot.yaml not found (set WAGGLE_TEAM_SHARED or put the team folder at ../shared)")
    scenario = yaml.safe_load(example_path("depot").read_text())
    scenario["map"] = str(depot)
    scenario["robots"][0]["odometry"] = PERFECT_ODOMETRY
    # the parcel on the floor by the first goal is on no map and in no track: only the depth scan shows it, and
    # this loop feeds no scan (a route that happened to miss it passed here, one 0.3 m farther from the shelves
    # pushed it)
    scenario["packages"] = []
    world = World.from_scenario(scenario, seed=1)
    b = Behaviour(load_map(depot), BehaviourParams(start_pose=world.spawn_pose("package")))
    loop = SimLoop(world, b)
    loop.control()
    for goal in [(22.0, 4.1), (26.0, 12.0)]:
        assert b.on_goal(Goal(x=goal[0], y=goal[1]), world.time), b.detail
        out = loop.run(90.0, until=lambda o: o.state.state != "going_to_goal")
        x, y, _ = world.true_pose("package")
        assert "reached" in out.state.detail, out.state.detail
        assert math.hypot(x - goal[0], y - goal[1]) < 0.15
    assert loop.collisions == [], loop.collisions[:3]


@pytest.mark.parametrize("kind, distance_m, lateral_m, method", [
    ("messenger", 1.0, 0.0, "top"),  # at its following distance the messenger's bottom is below the image
    ("messenger", 1.5, 0.5, "floor"),
    ("messenger", 3.0, 0.0, "floor"),
    ("package", 2.0, 0.5, "floor"),
    ("package", 4.0, 0.0, "height"),
    ("person", 1.5, 0.0, "floor"),  # the human following distance: head cut, feet visible
    ("person", 3.0, 0.5, "floor"),
    ("person", 5.0, 0.5, "height"),  # whole body in view: box size
])
def test_box_ranging_on_rendered_boxes(kind, distance_m, lateral_m, method):
    """Box-only ranging (no depth) against the simulator's rendered models and their ground-truth boxes."""
    from services.plan.follow import box_range_bearing
    from shared.messages import Box

    scenario = {"robots": [{"name": "observer", "kind": "package", "pose": [2.0, 3.0, 0]}], "humans": []}
    where = [2.0 + distance_m, 3.0 + lateral_m, 180]
    if kind == "person":
        scenario["humans"].append({"name": "alice", "pose": where, "body": "neutral"})
        label = "person"
    else:
        scenario["robots"].append({"name": "target", "kind": kind, "pose": where})
        label = world_mod.ROBOT_KINDS[kind].label
    world = World.from_scenario(scenario, seed=1)
    frame = world.render_camera("observer")
    (gt,) = [b for b in frame.boxes if b.label == label]
    p = BehaviourParams()
    got = box_range_bearing(Box(label=label, x1=gt.x1, y1=gt.y1, x2=gt.x2, y2=gt.y2), world.camera_info("observer"),
                            p.target_height_m[label], p.near_surface_m[label], p.target_width_m[label])
    assert got.method == method
    assert got.range_m == pytest.approx(math.hypot(distance_m, lateral_m), abs=0.06)
    assert math.degrees(got.bearing_rad) == pytest.approx(math.degrees(math.atan2(lateral_m, distance_m)), abs=2.5)
