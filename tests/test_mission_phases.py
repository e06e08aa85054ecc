"""The mission runner's waiting and process checks, and report.json's fields, without zenoh or processes.

A stand-in judge makes sim time pass on every read; stand-in supervisors have the ``step()`` and ``failure``
of ``shared.supervisor.Supervisor``.
"""

from __future__ import annotations

import math

import pytest

from sim_bridge.demo import step_supervisors
from sim_bridge.mission import walks
from sim_bridge.mission.judge import Seen
from sim_bridge.mission.phases import DemoError, MissionRunner, PhaseResult
from sim_bridge.mission.report import build_report
from sim_bridge.mission.scenario import Mission


class FakeJudge:
    """The judge's reading side: sim time advances 0.1 s per read; nobody has a pose or a state."""

    def __init__(self) -> None:
        self.t = 0.0
        self.seen = Seen()

    def now(self) -> float:
        self.t += 0.1
        return self.t

    def state(self, robot: str) -> str:
        return "no state yet"

    def pose(self, name: str):
        return None


class FakeSupervisor:
    """``step()`` and ``failure`` as ``shared.supervisor.Supervisor`` has them."""

    def __init__(self, failure: str | None = None) -> None:
        self.failure = failure
        self.steps = 0

    def step(self) -> None:
        self.steps += 1


def runner(check_processes, wall_left_s: float = 60.0) -> MissionRunner:
    import time

    return MissionRunner(FakeJudge(), Mission(), static=None, wall_deadline=time.monotonic() + wall_left_s,
                         check_processes=check_processes)


def test_step_supervisors_steps_them_all_and_names_the_first_failure():
    sups = [FakeSupervisor(), FakeSupervisor("plan (package) exited with code 2: 'plan.speed' must be a number"),
            FakeSupervisor("dance (messenger) exited with code 2")]
    assert step_supervisors(sups) == "plan (package) exited with code 2: 'plan.speed' must be a number"
    assert [s.steps for s in sups] == [1, 1, 1]
    fine = [FakeSupervisor(), FakeSupervisor()]
    assert step_supervisors(fine) is None and [s.steps for s in fine] == [1, 1]


def test_a_process_problem_ends_the_wait_with_its_line():
    answers = iter([None, None, "detect (package) exited with code 2: bad config"])
    calls = []

    def check():
        calls.append(1)
        return next(answers)

    r = runner(check)
    with pytest.raises(DemoError) as err:
        r.wait("point", "the messenger to read go_to", lambda: False, sim_timeout_s=100.0)
    assert (err.value.phase, err.value.expected) == ("point", "the messenger to read go_to")
    assert err.value.seen == "detect (package) exited with code 2: bad config"
    assert len(calls) == 3


def test_a_wait_returns_what_it_waited_for_and_times_out_in_sim_time():
    r = runner(lambda: None)
    values = iter([0, None, "there"])
    assert r.wait("point", "something", lambda: next(values), sim_timeout_s=100.0) == "there"
    with pytest.raises(DemoError, match=r"nothing within 1 s of sim time"):
        r.wait("stop", "every robot to halt", lambda: False, sim_timeout_s=1.0)


def test_startup_fails_on_a_process_problem_and_the_phase_is_recorded(capsys):
    r = runner(lambda: "pose (messenger) exited with code 2: unknown option")
    with pytest.raises(DemoError):
        r.run_phase("startup", lambda: r.startup({"package": ("plan",)}, timeout_wall_s=5.0))
    [phase] = r.phases
    assert isinstance(phase, PhaseResult) and phase.name == "startup" and not phase.ok
    assert phase.detail == "expected every service to start; saw pose (messenger) exited with code 2: unknown option"
    assert "FAIL startup" in capsys.readouterr().out


def test_the_report_has_the_goals_the_phases_and_the_failure():
    r = runner(lambda: None)
    r.run_phase("point", lambda: "messenger read go_to")
    r.intended, r.decoded, r.reached = (7.5, 4.4), (7.2, 4.0), True
    failure = DemoError("go_to_goal", "the package robot to reach the decoded goal", "nothing")
    report = build_report(r, None, r.m, failure, wall_s=123.456)
    assert report["success"] is False and report["wall_s"] == 123.5 and report["isolation"] is None
    assert [p["name"] for p in report["phases"]] == ["point"] and report["phases"][0]["ok"]
    assert report["goal"] == {"intended": [7.5, 4.4], "decoded": [7.2, 4.0], "error_m": pytest.approx(0.5),
                              "reached": True}
    assert report["failure"] == {"phase": "go_to_goal", "expected": "the package robot to reach the decoded goal",
                                 "seen": "nothing"}
    early = build_report(None, None, Mission(destination=(1.0, -2.0)), None, wall_s=3.0)
    assert early["success"] is True and early["phases"] == [] and "failure" not in early
    assert early["goal"] == {"intended": [1.0, -2.0], "decoded": None, "error_m": None, "reached": False}
    assert math.isclose(early["wall_s"], 3.0)


def test_stop_after_decode_is_the_only_value_a_scenario_may_give():
    from sim_bridge.mission.scenario import load_mission

    assert load_mission({"mission": {"stop_after": "decode"}}, {}).stop_after == "decode"
    assert load_mission({}, {}).stop_after == ""
    with pytest.raises(ValueError, match="mission.stop_after"):
        load_mission({"mission": {"stop_after": "go_to_goal"}}, {})


def test_the_report_carries_the_decoded_triangle_against_truth():
    r = runner(lambda: None)
    r.decoded = (2.5, 3.0)
    r.decode_measure = {"theta_decoded_deg": 10.0, "theta_needed_deg": 12.0, "r_decoded_m": 4.9,
                        "r_needed_m": 5.0, "goal_error_m": 0.2}
    rep = build_report(r, None, Mission(), None, 1.0)
    assert rep["decode"]["theta_needed_deg"] == 12.0 and rep["decode"]["goal_error_m"] == 0.2
    assert build_report(runner(lambda: None), None, Mission(), None, 1.0)["decode"] is None


def test_a_spent_wall_budget_says_how_far_the_sim_got_and_how_to_give_it_longer():
    r = runner(lambda: None, wall_left_s=-1.0)  # the budget is already spent
    with pytest.raises(DemoError) as err:
        r.wait("circle", "the messenger to draw a circle", lambda: False, sim_timeout_s=100.0)
    seen = err.value.seen
    assert seen.startswith("the demo's wall-time budget ran out (")
    assert " s of sim time in " in seen and "--wall-timeout" in seen


class StoppedClockJudge(FakeJudge):
    """A judge whose simulator's clock advances for three reads, then stands still."""

    def now(self) -> float:
        if self.t < 0.3:
            self.t = round(self.t + 0.1, 1)
        return self.t


def test_a_clock_that_stands_still_ends_the_wait_long_before_the_wall_budget():
    import time

    r = MissionRunner(StoppedClockJudge(), Mission(), static=None, wall_deadline=time.monotonic() + 60.0,
                      check_processes=lambda: None, pump=lambda: time.sleep(0.01), stall_wall_s=0.2)
    start = time.monotonic()
    with pytest.raises(DemoError) as err:
        r.wait("circle", "the messenger to draw a circle", lambda: False, sim_timeout_s=100.0)
    assert err.value.seen.startswith("the simulator's clock stood still at 0.3 s of sim time for ")
    assert time.monotonic() - start < 5.0  # the feature: it is told well before the 60 s budget


def test_a_clock_that_keeps_moving_is_never_called_stalled():
    import time

    r = MissionRunner(FakeJudge(), Mission(), static=None, wall_deadline=time.monotonic() + 60.0,
                      check_processes=lambda: None, pump=lambda: time.sleep(0.01), stall_wall_s=0.05)
    with pytest.raises(DemoError, match=r"nothing within 2 s of sim time"):
        r.wait("stop", "every robot to halt", lambda: False, sim_timeout_s=2.0)


def test_the_cpu_report_names_each_process_and_skips_a_launcher_that_cannot_say():
    from sim_bridge.demo import cpu_line, cpu_report

    class Measured(FakeSupervisor):
        def cpu_seconds(self):
            return {"detect-1": 73.2, "plan-1": 15.0}

    cpu = cpu_report({"package": [], "messenger": []}, [Measured(), FakeSupervisor()])
    # "demo" is this (pytest) process, whose CPU can be anything: largest first, wherever it falls
    assert [n for n in cpu["processes"] if n != "demo"] == ["package/detect-1", "package/plan-1"]
    assert "messenger/detect-1" not in cpu["processes"] and cpu["processes"]["demo"] >= 0.0
    assert cpu["total"] == pytest.approx(88.2 + cpu["processes"]["demo"], abs=0.1)
    assert list(cpu["processes"].values()) == sorted(cpu["processes"].values(), reverse=True)
    line = cpu_line(cpu)
    assert line.startswith(f"CPU {cpu['total']:.0f} s on {cpu['cores']} cores: ") and "package/detect-1 73" in line


class TimedJudge(FakeJudge):
    """A judge whose world changes at set sim times (``events``: (t, fn)); the human's orders are recorded."""

    def __init__(self, events) -> None:
        super().__init__()
        self.events = sorted(events, key=lambda e: e[0])
        self.orders: list[dict] = []

    def now(self) -> float:
        t = super().now()
        while self.events and self.events[0][0] <= t:
            self.events.pop(0)[1](self.seen)
        return t

    def human(self, **kw) -> None:
        self.orders.append(kw)


def test_with_no_room_in_front_of_the_package_robot_she_steps_in_once_the_messenger_draws(monkeypatch):
    from shared.messages import BehaviourState, Classification, GestureProgress, HumanCommand
    from sim_bridge.mission import human_walks

    judge = TimedJudge([
        (1.0, lambda s: s.commands.setdefault("messenger", []).append(HumanCommand(command="follow_me", stamp=1.0))),
        (3.0, lambda s: s.progress.append(GestureProgress(shape="square", phase="approach: driving", stamp=3.0))),
        (6.0, lambda s: s.progress.append(GestureProgress(shape="square", phase="side 1", stamp=6.0))),
        (9.0, lambda s: s.progress.append(GestureProgress(shape="square", phase="done", done=True, stamp=9.0))),
        (9.5, lambda s: s.shapes.append(Classification(shape="square", confidence=0.9, stamp=9.5))),
        (10.0, lambda s: s.states.__setitem__("package", BehaviourState(state="following_human", stamp=10.0))),
    ])
    import time

    r = MissionRunner(judge, Mission(), static=None, wall_deadline=time.monotonic() + 60.0,
                      check_processes=lambda: None)
    walks_tried = []

    def walk_in_front_of_package(phase, robot, distances, offsets, face_away=False,
                                 room_wait_s=human_walks.ROOM_WAIT_S, half_width_m=walks.VIEW_HALF_WIDTH_M):
        drawing = r._drawing("square", 0.0)
        walks_tried.append((robot, room_wait_s, drawing, face_away, half_width_m))
        return drawing  # a spot in front of it only once it has squared up to the messenger drawing

    monkeypatch.setattr(r, "human_walks_in_front_of_messenger", lambda phase: None)
    monkeypatch.setattr(r, "human_walks_in_front_of", walk_in_front_of_package)
    line = r.order("square", "follow_me", "follow_me", "square", "following_human")
    package = r.m.package
    # standing to be followed, her arms down: only her body need be in view
    body = walks.BODY_HALF_WIDTH_M
    assert walks_tried == [(package, None, False, True, body), (package, human_walks.ROOM_WAIT_S, True, True, body)]
    assert "package robot read square" in line
    assert judge.orders[0] == {"body": "follow_me"}


def test_the_human_gives_up_on_a_robot_facing_a_wall_or_says_so_at_once(monkeypatch):
    from sim_bridge.mission import human_walks, walks

    r = runner(lambda: None)
    r._clearance = object()  # the walk itself is stood in for
    r.judge.pose = lambda name: (0.0, 0.0, 0.0)
    monkeypatch.setattr(walks, "walk_in_front_of", lambda *a, **k: None)  # no room in front of it, ever
    assert r.human_walks_in_front_of("square", r.m.package, (3.2,), (22,), room_wait_s=None) is False
    start = r.judge.t
    with pytest.raises(DemoError, match=r"a spot in front of the .* none in 20 s"):
        r.human_walks_in_front_of("square", r.m.package, (3.2,), (22,))
    assert r.judge.t - start >= human_walks.ROOM_WAIT_S


def test_the_judge_keeps_what_a_robot_believed_of_its_pose_from_its_own_keys():
    """Diagnostics: map -> odom (its localize service) composed with its odometry, ~10 Hz, looked up by stamp."""
    from shared import keys
    from shared.messages import Odometry, Pose2D, encode
    from shared.service import InProcessBus
    from sim_bridge.mission.judge import Judge

    buses = {d: InProcessBus() for d in ("sim", "package", "messenger")}
    judge = Judge({d: b.transport() for d, b in buses.items()}, Mission())
    robot = buses["messenger"].transport()
    robot.publish(keys.odom("messenger"), encode(Odometry(x=1.0, stamp=0.5)))  # no map frame yet: no belief
    robot.publish(keys.map_to_odom("messenger"), encode(Pose2D(x=-3.0, y=2.0, yaw=math.pi / 2, stamp=0.9)))
    for k in range(21):  # 32 Hz odometry, 1.0-1.625 s, driving along odom's x
        robot.publish(keys.odom("messenger"), encode(Odometry(x=0.1 * k, yaw=0.1, stamp=1.0 + k / 32)))
    assert judge.belief_at("messenger", 0.95) is None
    x, y, yaw = judge.belief_at("messenger", 1.45)
    # kept every 0.1 s or more (every 4th, 0.125 s apart): the one at 1.375 s (odom x 1.2) -> map (-3, 2 + 1.2),
    # facing +y and 0.1 rad more
    assert (x, y, yaw) == pytest.approx((-3.0, 3.2, math.pi / 2 + 0.1))
    assert len(judge.seen.beliefs["messenger"]) == 6 and judge.belief_at("package", 2.0) is None


def test_the_judge_counts_what_each_robot_touched():
    from shared import keys
    from shared.messages import Collision, encode
    from shared.service import InProcessBus
    from sim_bridge.mission.judge import Judge

    buses = {d: InProcessBus() for d in ("sim", "package", "messenger")}
    judge = Judge({d: b.transport() for d, b in buses.items()}, Mission())
    pkg = buses["package"].transport()
    for t, other in ((3.0, "messenger"), (3.5, "messenger"), (9.0, "map")):
        pkg.publish(keys.collisions("package"), encode(Collision(a="package", b=other, impulse=0.4, stamp=t)))
    pkg.publish(keys.collisions("package"), b"not a message")
    found = judge.contacts()
    assert found["counts"] == {"package": {"messenger": 2, "map": 1}} and judge.seen.bad == 1
    assert found["first"][0] == {"t": 3.0, "robot": "package", "touched": "messenger", "impulse": 0.4}
