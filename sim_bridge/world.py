"""The simulated world: pymunk physics of differential-drive robots and scripted humans, in process.

This module is pure: no zenoh, no threads, no wall clock. A :class:`World` is
deterministic for a scenario and seed, and is stepped by its owner (the zenoh
bridge in :mod:`sim_bridge.bridge`, or evaluation code directly).

It is one piece on purpose (about 620 lines): :class:`World` is a single object whose physics step, command
handling, odometry and sensor queries share the pymunk space and each robot's state. What stands apart
lives apart: the robots' specs in :mod:`sim_bridge.robot_specs`, the scripted humans' motion in
:mod:`sim_bridge.human_script`, their bodies in :mod:`sim_bridge.humans`, the map in :mod:`sim_bridge.static`.

API (others depend on these names)
----------------------------------
* ``World.from_scenario(scenario, seed=None)`` -- a :class:`~sim_bridge.scenario.Scenario`,
  a path, or a mapping; ``seed`` overrides the scenario's.
* ``world.step(dt=None)`` -- advance by ``dt`` seconds [s] in fixed physics steps of
  ``world.physics_dt`` (default 1/200 s); ``None`` is one physics step.
* ``world.time`` -- sim time [s].
* ``world.set_cmd_vel(robot, linear, angular, stamp=None) -> bool`` -- a velocity command
  (linear [m/s], angular [rad/s]); clamped to the robot's limits (counted as
  ``clamped``); NaN, infinities, non-numbers or values beyond any plausible robot
  (|linear| > 10 m/s, |angular| > 20 rad/s, as :class:`shared.messages.CmdVel`) are
  rejected, counted and **stop** the robot. ``stamp`` [s, sim time] defaults to now; a
  command whose stamp is more than ``CMD_TIMEOUT_S`` = 0.5 s old is stale, and the robot
  stops 0.5 s of sim time after the newest accepted command. ``emergency=True``
  (``CmdVel.emergency``) brakes at 4 m/s^2 instead of the normal limits (0.7 m/s -> 0 in 0.175 s).
* ``world.true_pose(name) -> (x, y, yaw)`` -- ground truth of a robot or human (map frame).
* ``world.odometry(robot) -> shared.messages.Odometry`` -- wheel odometry with the error
  model of :class:`OdometryParams`, in the robot's odom frame, which starts at
  (0, 0, 0) at its spawn pose.
* ``world.pop_collisions(robot) -> list[Collision]`` -- contacts since the last call.
* ``world.odom_to_map(robot, x, y, yaw)`` -- an odometry pose in the map frame via the true spawn pose.
* ``world.command_human(name, body=None, x=None, y=None, heading=None, walk_speed_m_s=0.8)`` -- order a
  human about now (walk there, then turn; take a pose), replacing the rest of its script.
* ``world.camera_info(robot)``, ``world.render_camera(robot)`` -> ``render.CameraFrame``,
  ``world.landmarks(robot, frame)`` -> ``[(human, (33, 4) array)]``: the sensors (rendering
  is lazy: nothing is rendered unless asked).
* ``world.robot_names``, ``world.human_names``, ``world.stations``, ``world.packages``,
  ``world.static`` (:class:`~sim_bridge.static.StaticWorld`), ``world.trail(name)``.

Robots (:data:`ROBOT_KINDS`)
----------------------------
========= ===================== ============== ========= ============== =====================
kind      like                  footprint      max speed max turn rate  accel lin / ang
========= ===================== ============== ========= ============== =====================
package   TurtleBot 2 (Kobuki)  0.354 m disc   0.7 m/s   180 deg/s (pi) 1.0 m/s2, 3.0 rad/s2
messenger TurtleBot 3 Burger    0.138 x 0.178  0.22 m/s  2.84 rad/s     1.0 m/s2, 4.0 rad/s2
========= ===================== ============== ========= ============== =====================

Odometry error model (defaults, :class:`OdometryParams`)
--------------------------------------------------------
Per robot and seed, fixed systematic errors are drawn once: a distance scale
error of 1-2 % (random sign; a wrong wheel radius), a heading drift of
0.7-1.3 deg per metre travelled (random sign; unequal wheel diameters), and a
turn scale error up to 1 % (wheel base). On top: random wheel slip (the ground
moves up to ~1 % less than the wheels, an Ornstein-Uhlenbeck process with a 2 s
time constant) and white noise growing with the square root of distance
(3 mm/sqrt(m), 0.15 deg/sqrt(m), 0.3 deg/sqrt(rad) of turning). Encoders count
wheel rotation, so a robot pushing against a wall keeps counting, as a real one
does. ``OdometryParams.perfect()`` switches every error off.

Examples
--------
>>> w = World.from_scenario({"robots": [{"name": "package", "kind": "package", "pose": [2, 3, 0]}]}, seed=1)
>>> for _ in range(20):     # 2 s of commands at 10 Hz; 5 m/s is above the 0.7 m/s limit: clamped
...     accepted = w.set_cmd_vel("package", 5.0, 0.0)
...     w.step(0.1)
>>> x, y, yaw = w.true_pose("package"); round(x, 2), round(y, 2), w.counters("package")["clamped"]
(3.15, 3.0, 20)
>>> w.set_cmd_vel("package", float("nan"), 0.0), w.counters("package")["rejected: not finite"]
(False, 1)
>>> del w
"""

from __future__ import annotations

import collections
import math
import os
import weakref
from dataclasses import replace
from typing import Any

import numpy as np
import pymunk

from shared.equations import wrap_angle
from shared.messages import CameraInfo, Collision, Odometry
from sim_bridge.human_script import BODY_BLEND_S, ScriptedHuman  # noqa: F401 - re-exported
from sim_bridge.humans import BodyDims, PoseAngles, gait_angles, human_landmarks_3d, pose_angles
from sim_bridge.robot_specs import ROBOT_KINDS, CameraSpec, OdometryParams, RobotSpec  # noqa: F401 - re-exported
from sim_bridge.scenario import BUILTIN_TESTBED, Scenario, load_scenario, parse_scenario
from sim_bridge.static import StaticWorld, map_world
from sim_bridge.static import testbed_world as _testbed_world

CMD_TIMEOUT_S = 0.5  # [s] of sim time: a robot without a fresh command stops
MAX_PLAUSIBLE_LINEAR = 10.0  # [m/s] beyond: garbage, rejected (as CmdVel.validate)
MAX_PLAUSIBLE_ANGULAR = 20.0  # [rad/s]
EMERGENCY_DECEL_MPS2 = 4.0  # [m/s^2] braking on CmdVel.emergency (>= 3.5; 0.7 m/s stops in 0.175 s, within 0.2 s)
EMERGENCY_DECEL_RPS2 = 12.0  # [rad/s^2]
WHEEL_FORCE_PER_KG = 20.0  # [N/kg] traction limit of the wheels (about 2 g: far above the accel limits)
WHEEL_TORQUE_PER_KGM2 = 200.0  # [N m / (kg m^2)] turning traction limit

_CT_ROBOT, _CT_HUMAN, _CT_STATIC = 1, 2, 3




class _Robot:
    def __init__(self, name: str, spec: RobotSpec, pose, odom: OdometryParams, camera: CameraSpec,
                 rng: np.random.Generator, index: int) -> None:
        self.name, self.spec, self.odom, self.camera, self.rng, self.index = name, spec, odom, camera, rng, index
        self.spawn = tuple(float(v) for v in pose)
        self.v_wheel = 0.0  # [m/s] wheel (encoder) speed after acceleration limits
        self.w_wheel = 0.0  # [rad/s]
        self.v_target = 0.0
        self.w_target = 0.0
        self.cmd_time = -math.inf  # sim time of the newest accepted command
        self.emergency = False  # braking at the emergency deceleration
        self.slip_v = 0.0
        self.slip_w = 0.0
        self.ox = self.oy = self.oyaw = 0.0  # odometry pose, odom frame
        self.odo_v = self.odo_w = 0.0
        self.counters: collections.Counter[str] = collections.Counter()
        self.collisions: collections.deque[Collision] = collections.deque(maxlen=256)
        self.trail: collections.deque[tuple[float, float, float]] = collections.deque(maxlen=50_000)
        self.body: pymunk.Body | None = None
        self.control: pymunk.Body | None = None
        self.frames = 0


class World:
    """See the module docstring."""

    def __init__(self, scenario: Scenario, seed: int | None = None) -> None:
        self.scenario = scenario
        self.seed = int(scenario.seed if seed is None else seed)
        self.physics_dt = 1.0 / float(scenario.physics_hz)
        self._steps = 0
        self._ss = np.random.SeedSequence(self.seed)
        if scenario.map == BUILTIN_TESTBED:
            self.static: StaticWorld = _testbed_world()
        else:
            from shared.maps import load_map

            self.static = map_world(load_map(scenario.map), height_m=scenario.wall_height_m,
                                    unknown_is_occupied=scenario.unknown_is_occupied)
        self.stations = dict(self.static.stations) | dict(scenario.stations)
        self.packages = [dict(name=p.name, x=p.x, y=p.y, z=p.z, size=p.size) for p in scenario.packages]
        self.space = pymunk.Space()
        self.space.iterations = 15
        self._shape_names: dict[pymunk.Shape, str] = {}
        self._build_static()
        children = self._ss.spawn(len(scenario.robots) + 2)
        self._render_ss = children[-1]
        self.robots: dict[str, _Robot] = {}
        for i, entry in enumerate(scenario.robots):
            spec = ROBOT_KINDS[entry.kind]
            rng = np.random.default_rng(children[i])
            odom = replace(OdometryParams(), **scenario.odometry)
            odom = replace(odom, **entry.odometry).resolve(rng)
            camera = replace(spec.camera, **entry.camera)
            robot = _Robot(entry.name, spec, entry.pose, odom, camera, rng, i)
            self._add_robot_body(robot)
            self.robots[entry.name] = robot
        self.humans: dict[str, ScriptedHuman] = {}
        self.landmark_misses: dict[str, dict[str, int]] = {}  # robot -> envelope rule -> people it lost (landmarks)
        for entry in scenario.humans:
            human = ScriptedHuman(entry, BodyDims().scaled(entry.height_m / 1.75))
            self._add_human_body(human)
            self.humans[entry.name] = human
        me = weakref.ref(self)  # no World <-> Space cycle: both go when the World does

        def on_contact(arbiter, space, data) -> None:
            world = me()
            if world is not None:
                world._on_contact(arbiter, space, data)

        self.space.on_collision(_CT_ROBOT, None, post_solve=on_contact)
        self._check_spawns()
        self._renderers: dict[str, Any] = {}
        self._human_face_cache: dict[str, tuple[tuple, Any]] = {}
        self._record_trails()

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_scenario(cls, scenario: Scenario | str | os.PathLike | dict, seed: int | None = None) -> World:
        if isinstance(scenario, Scenario):
            sc = scenario
        elif isinstance(scenario, dict):
            sc = parse_scenario(scenario)
        else:
            sc = load_scenario(scenario)
        return cls(sc, seed=seed)

    def _build_static(self) -> None:
        body = self.space.static_body
        for b in self.static.boxes:
            if not b.is_solid:
                continue
            shape = pymunk.Poly(body, [tuple(p) for p in b.footprint()])
            shape.friction, shape.elasticity, shape.collision_type = 0.6, 0.0, _CT_STATIC
            self.space.add(shape)
            self._shape_names[shape] = b.name.split(":")[0] if b.name.startswith("map:") else b.name
        # an invisible fence round the world's extent: nothing drives off the map
        st = self.static
        corners = [(st.x_min, st.y_min), (st.x_max, st.y_min), (st.x_max, st.y_max), (st.x_min, st.y_max)]
        for a, b in zip(corners, corners[1:] + corners[:1], strict=True):
            seg = pymunk.Segment(body, a, b, 0.02)
            seg.friction, seg.collision_type = 0.6, _CT_STATIC
            self.space.add(seg)
            self._shape_names[seg] = "boundary"
        for p in self.packages:
            if p["z"] <= 0.01:
                h = p["size"] / 2
                shape = pymunk.Poly(body, [(p["x"] - h, p["y"] - h), (p["x"] + h, p["y"] - h),
                                           (p["x"] + h, p["y"] + h), (p["x"] - h, p["y"] + h)])
                shape.friction, shape.collision_type = 0.6, _CT_STATIC
                self.space.add(shape)
                self._shape_names[shape] = f"package:{p['name']}"

    def _add_robot_body(self, r: _Robot) -> None:
        s = r.spec
        if s.radius_m > 0:
            moment = pymunk.moment_for_circle(s.mass_kg, 0, s.radius_m)
            body = pymunk.Body(s.mass_kg, moment)
            shape = pymunk.Circle(body, s.radius_m)
        else:
            moment = pymunk.moment_for_box(s.mass_kg, (s.length_m, s.width_m))
            body = pymunk.Body(s.mass_kg, moment)
            shape = pymunk.Poly.create_box(body, (s.length_m, s.width_m))
        body.position = (r.spawn[0], r.spawn[1])
        body.angle = r.spawn[2]
        shape.friction, shape.elasticity, shape.collision_type = 0.5, 0.0, _CT_ROBOT
        shape.filter = pymunk.ShapeFilter(group=r.index + 1)  # its own scanner's rays pass through it
        # The wheels: a kinematic control body moves at the wheel speeds, and force-limited joints drag
        # the robot after it (pymunk's top-down "tank" pattern). Contacts are hard constraints, so a
        # robot cannot push through a wall; the pivot also keeps it from sliding sideways.
        control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        control.position = body.position
        control.angle = body.angle
        pivot = pymunk.PivotJoint(control, body, (0, 0), (0, 0))
        pivot.max_bias = 0.0
        pivot.max_force = WHEEL_FORCE_PER_KG * s.mass_kg
        gear = pymunk.GearJoint(control, body, 0.0, 1.0)
        gear.error_bias = 0.0
        gear.max_bias = 0.0
        gear.max_force = WHEEL_TORQUE_PER_KGM2 * moment
        self.space.add(body, shape, control, pivot, gear)
        self._shape_names[shape] = r.name
        r.body = body
        r.control = control

    def _add_human_body(self, h: ScriptedHuman) -> None:
        body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        body.position = (h.x, h.y)
        shape = pymunk.Circle(body, h.dims.collision_radius)
        shape.friction, shape.collision_type = 0.5, _CT_HUMAN
        self.space.add(body, shape)
        self._shape_names[shape] = h.name
        h.body = body

    def _check_spawns(self) -> None:
        """A robot or person that starts inside an obstacle (or another body) is a scenario error."""
        from sim_bridge.scenario import ScenarioError

        bodies = [(f"robots[{i}].pose", e.name, self.robots[e.name].body) for i, e in enumerate(self.scenario.robots)]
        bodies += [(f"humans[{i}].pose", e.name, self.humans[e.name].body) for i, e in enumerate(self.scenario.humans)]
        for where, name, body in bodies:
            for shape in body.shapes:
                hits = [h for h in self.space.shape_query(shape) if h.shape is not None and h.shape.body is not body]
                if hits:
                    other = self._shape_names.get(hits[0].shape, "an obstacle")
                    x, y = body.position
                    raise ScenarioError(f"{self.scenario.source}: field '{where}': {name} at ({x:.2f}, {y:.2f}) "
                                        f"overlaps {other}")

    def _on_contact(self, arbiter: pymunk.Arbiter, space, data) -> None:
        if not arbiter.is_first_contact:
            return
        a, b = arbiter.shapes
        na, nb = self._shape_names.get(a, "?"), self._shape_names.get(b, "?")
        impulse = float(arbiter.total_impulse.length)
        for me, other in ((na, nb), (nb, na)):
            robot = self.robots.get(me)
            if robot is None:
                continue
            last = robot.collisions[-1] if robot.collisions else None
            if last is not None and last.b == other and last.stamp == self.time:
                continue  # the handler runs once per ordering of two robots: one contact, reported once
            robot.collisions.append(Collision(a=me, b=other, impulse=impulse, stamp=self.time))
            robot.counters["collisions"] += 1

    # ------------------------------------------------------------------ commands

    def set_cmd_vel(self, robot: str, linear: Any, angular: Any, stamp: Any = None, emergency: bool = False) -> bool:
        """Command a robot (see the module docstring). Returns True if the command was accepted.

        ``emergency=True`` is an emergency stop (``CmdVel.emergency``): the robot brakes at
        ``EMERGENCY_DECEL_MPS2`` whatever ``linear``/``angular`` say.
        """
        r = self.robots[robot]
        if emergency is True:
            r.counters["emergency stops"] += 1
            self._stop(r)
            r.emergency = True
            return True
        reason = None
        values = (linear, angular) if stamp is None else (linear, angular, stamp)
        if any(isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) for v in values):
            reason = "rejected: not a number"
        elif not all(math.isfinite(float(v)) for v in values):
            reason = "rejected: not finite"
        elif abs(float(linear)) > MAX_PLAUSIBLE_LINEAR or abs(float(angular)) > MAX_PLAUSIBLE_ANGULAR:
            reason = "rejected: implausible"
        elif stamp is not None and float(stamp) < 0:
            reason = "rejected: negative stamp"
        if reason is not None:
            r.counters[reason] += 1
            self._stop(r)
            return False
        now = self.time
        t_cmd = now if stamp is None else min(float(stamp), now)
        if now - t_cmd > CMD_TIMEOUT_S:
            r.counters["stale"] += 1
            return False
        lin, ang = float(linear), float(angular)
        v = min(max(lin, -r.spec.max_linear_mps), r.spec.max_linear_mps)
        w = min(max(ang, -r.spec.max_angular_rps), r.spec.max_angular_rps)
        if v != lin or w != ang:
            r.counters["clamped"] += 1
        r.counters["accepted"] += 1
        r.v_target, r.w_target = v, w
        r.cmd_time = max(r.cmd_time, t_cmd)
        r.emergency = False
        return True

    def _stop(self, r: _Robot) -> None:
        r.v_target = r.w_target = 0.0
        r.cmd_time = -math.inf

    def stop(self, robot: str) -> None:
        """Stop a robot now (target speed zero; it still decelerates within its limits)."""
        self._stop(self.robots[robot])

    # ------------------------------------------------------------------ stepping

    @property
    def time(self) -> float:
        """Sim time [s]."""
        return self._steps * self.physics_dt

    def step(self, dt: float | None = None) -> None:
        """Advance the world by ``dt`` seconds (rounded to whole physics steps; None = one step)."""
        n = 1 if dt is None else max(0, int(round(float(dt) / self.physics_dt)))
        for _ in range(n):
            self._physics_step()

    def _physics_step(self) -> None:
        dt = self.physics_dt
        now = self.time
        for r in self.robots.values():
            # Chipmunk moves bodies at the start of a step with the velocities solved in the previous
            # one, so the wheels' previous speeds are what moves the robot in this step: count them
            # first, then set the new ones.
            self._integrate_odometry(r, dt)
            self._drive(r, now, dt)
        t_next = now + dt
        for h in self.humans.values():
            x1, y1 = h.position_at(t_next)
            hd1 = h.heading_at(t_next)
            h.body.velocity = ((x1 - h.x) / dt, (y1 - h.y) / dt)
            h.body.angular_velocity = wrap_angle(hd1 - h.heading) / dt
        self.space.step(dt)
        self._steps += 1
        t = self.time
        for h in self.humans.values():
            x1, y1 = h.position_at(t)
            h.distance += math.hypot(x1 - h.x, y1 - h.y)
            h.x, h.y, h.heading = x1, y1, h.heading_at(t)
            h.body.position = (h.x, h.y)
            h.body.angle = h.heading
            h.body.velocity = (0.0, 0.0)
        if self._steps % max(1, int(round(0.1 / dt))) == 0:
            self._record_trails()

    def _drive(self, r: _Robot, now: float, dt: float) -> None:
        s = r.spec
        if now - r.cmd_time > CMD_TIMEOUT_S and (r.v_target or r.w_target):
            r.v_target = r.w_target = 0.0
            r.counters["timeout stops"] += 1
        acc_v, acc_w = s.max_linear_acc_mps2, s.max_angular_acc_rps2
        if r.emergency:
            acc_v, acc_w = max(acc_v, EMERGENCY_DECEL_MPS2), max(acc_w, EMERGENCY_DECEL_RPS2)
        dv = r.v_target - r.v_wheel
        r.v_wheel += min(max(dv, -acc_v * dt), acc_v * dt)
        dw = r.w_target - r.w_wheel
        r.w_wheel += min(max(dw, -acc_w * dt), acc_w * dt)
        o = r.odom
        if o.slip_std > 0:
            a = dt / o.slip_tau_s
            k = o.slip_std * math.sqrt(2 * a)
            n = r.rng.standard_normal(2)
            r.slip_v += -a * r.slip_v + k * n[0]
            r.slip_w += -a * r.slip_w + k * n[1]
        v_true = r.v_wheel * (1.0 - min(abs(r.slip_v), 0.5))
        w_true = r.w_wheel * (1.0 - min(abs(r.slip_w), 0.5))
        body = r.body
        # executed in the next step, which turns from angle + omega*dt: aim at that step's mid heading
        mid = body.angle + body.angular_velocity * dt + 0.5 * w_true * dt
        c, sn = math.cos(mid), math.sin(mid)
        r.control.position = body.position  # (the joints only match velocities; keep the two together)
        r.control.velocity = (v_true * c, v_true * sn)
        r.control.angular_velocity = w_true

    def _integrate_odometry(self, r: _Robot, dt: float) -> None:
        o = r.odom
        ds = r.v_wheel * dt
        dth = r.w_wheel * dt
        ds_m = ds * (1.0 + o.scale_error)
        dth_m = dth * (1.0 + o.turn_scale_error) + math.radians(o.heading_drift_deg_per_m) * ds
        if o.noise_dist_m_per_sqrt_m or o.noise_yaw_deg_per_sqrt_m or o.noise_yaw_deg_per_sqrt_rad:
            if ds or dth:
                n = r.rng.standard_normal(3)
                ds_m += o.noise_dist_m_per_sqrt_m * math.sqrt(abs(ds)) * n[0]
                dth_m += (math.radians(o.noise_yaw_deg_per_sqrt_m) * math.sqrt(abs(ds)) * n[1]
                          + math.radians(o.noise_yaw_deg_per_sqrt_rad) * math.sqrt(abs(dth)) * n[2])
        mid = r.oyaw + 0.5 * dth_m
        r.ox += ds_m * math.cos(mid)
        r.oy += ds_m * math.sin(mid)
        r.oyaw = wrap_angle(r.oyaw + dth_m)
        r.odo_v = r.v_wheel * (1.0 + o.scale_error)
        r.odo_w = r.w_wheel * (1.0 + o.turn_scale_error) + math.radians(o.heading_drift_deg_per_m) * r.v_wheel

    def _record_trails(self) -> None:
        for r in self.robots.values():
            r.trail.append(self.true_pose(r.name))
        for h in self.humans.values():
            h.trail.append((h.x, h.y, h.heading))

    # ------------------------------------------------------------------ queries

    @property
    def robot_names(self) -> list[str]:
        return list(self.robots)

    @property
    def human_names(self) -> list[str]:
        return list(self.humans)

    def robot_kind(self, robot: str) -> str:
        return self.robots[robot].spec.kind

    def robot_spec(self, robot: str) -> RobotSpec:
        return self.robots[robot].spec

    def true_pose(self, name: str) -> tuple[float, float, float]:
        """Ground-truth map pose (x [m], y [m], yaw [rad]) of a robot or human."""
        if name in self.robots:
            b = self.robots[name].body
            return float(b.position.x), float(b.position.y), float(wrap_angle(float(b.angle)))
        h = self.humans[name]
        return float(h.x), float(h.y), float(wrap_angle(h.heading))

    def true_velocity(self, robot: str) -> tuple[float, float]:
        """Ground-truth forward speed [m/s] and turn rate [rad/s] of a robot."""
        b = self.robots[robot].body
        c, s = math.cos(b.angle), math.sin(b.angle)
        return float(b.velocity.x * c + b.velocity.y * s), float(b.angular_velocity)

    def odometry(self, robot: str) -> Odometry:
        """Wheel odometry now, odom frame (starts at 0, 0, 0 at the spawn pose)."""
        r = self.robots[robot]
        return Odometry(x=float(r.ox), y=float(r.oy), yaw=float(r.oyaw), linear=r.odo_v, angular=r.odo_w,
                        stamp=self.time)

    def odom_to_map(self, robot: str, x: float, y: float, yaw: float) -> tuple[float, float, float]:
        """An odom-frame pose of ``robot`` in the map frame, through its true spawn pose (evaluation,
        top-view odometry trails: a robot itself only knows its start pose if it is told)."""
        sx, sy, syaw = self.robots[robot].spawn
        c, s = math.cos(syaw), math.sin(syaw)
        return sx + c * x - s * y, sy + s * x + c * y, float(wrap_angle(syaw + yaw))

    def odometry_params(self, robot: str) -> OdometryParams:
        """The resolved error model of a robot (evaluation only: a robot cannot know it)."""
        return self.robots[robot].odom

    def spawn_pose(self, robot: str) -> tuple[float, float, float]:
        return self.robots[robot].spawn

    def counters(self, robot: str) -> collections.Counter[str]:
        """accepted / clamped / rejected: ... / stale / timeout stops / collisions."""
        return self.robots[robot].counters

    def pop_collisions(self, robot: str) -> list[Collision]:
        r = self.robots[robot]
        out = list(r.collisions)
        r.collisions.clear()
        return out

    def human_state(self, name: str) -> tuple[float, float, float, PoseAngles]:
        """(x, y, heading, joint angles) of a human now, the gait included."""
        h = self.humans[name]
        angles = h.angles_at(self.time)
        x1, y1 = h.position_at(self.time + 0.05)
        if math.hypot(x1 - h.x, y1 - h.y) > 0.05 * 0.05:  # walking faster than 5 cm/s: swing the legs
            angles = gait_angles(angles, h.distance * 2 * math.pi / 1.3)
        return h.x, h.y, h.heading, angles

    def command_human(self, name: str, body: str | None = None, x: float | None = None, y: float | None = None,
                      heading: float | None = None, walk_speed_m_s: float = 0.8) -> None:
        """Order a human about now (the demo plays the human this way): a named body pose, a place
        to walk to [m] at ``walk_speed_m_s``, a heading to end with [rad]. Unknown names raise ValueError."""
        if name not in self.humans:
            raise ValueError(f"no human named {name!r}")
        angles = pose_angles(body) if body else None
        if not 0.0 < walk_speed_m_s <= 3.0:
            raise ValueError("walk speed must lie in (0, 3] m/s")
        self.humans[name].order(self.time, angles, x, y, heading, walk_speed_m_s)

    def human_landmarks(self, name: str) -> np.ndarray:
        """(33, 3) map-frame BlazePose landmarks of a human now."""
        x, y, hd, angles = self.human_state(name)
        return human_landmarks_3d(angles, x, y, hd, self.humans[name].dims)

    def trail(self, name: str) -> list[tuple[float, float, float]]:
        """True poses every 0.1 s of sim time (bounded)."""
        return list(self.robots[name].trail if name in self.robots else self.humans[name].trail)

    def camera_spec(self, robot: str) -> CameraSpec:
        return self.robots[robot].camera

    def camera_info(self, robot: str) -> CameraInfo:
        info = self.robots[robot].camera.info()
        info.stamp = self.time
        return info

    # ------------------------------------------------------------------ sensors

    def _renderer(self, robot: str):
        from sim_bridge.faces import concat
        from sim_bridge.models import package_box_faces
        from sim_bridge.render import Renderer, RenderParams

        rend = self._renderers.get(robot)
        if rend is None:
            r = self.robots[robot]
            boxes = []
            for k, p in enumerate(self.packages):
                fs = package_box_faces(p["x"], p["y"], p["z"], p["size"])
                fs.obj[:] = k  # one z-buffer group per package
                boxes.append(fs)
            extra = concat(boxes) if boxes else None
            params = RenderParams(**self.scenario.render)
            rend = Renderer(r.camera.info(), params, self.static, seed=self.seed + 7919 * (r.index + 1),
                            extra_static=extra, texture=self._texture())
            self._renderers[robot] = rend
        return rend

    def _texture(self):
        cached = getattr(self, "_floor_tex", None)
        if cached is None:
            from sim_bridge.render import floor_texture

            cached = self._floor_tex = floor_texture(self.static, seed=self.seed)
        return cached

    def dynamic_objects(self, exclude: str | None = None) -> list:
        """What cameras see moving: robots (but ``exclude``) and humans, as render.DynamicObject."""
        from sim_bridge.models import MESSENGER_HEIGHT_M, PACKAGE_HEIGHT_M, human_faces, robot_faces
        from sim_bridge.render import DynamicObject

        cache = getattr(self, "_robot_faces", None)
        if cache is None:
            cache = self._robot_faces = {k: robot_faces(k) for k in ROBOT_KINDS}
        out = []
        for name, r in self.robots.items():
            if name == exclude:
                continue
            x, y, yaw = self.true_pose(name)
            h = PACKAGE_HEIGHT_M if r.spec.kind == "package" else MESSENGER_HEIGHT_M
            out.append(DynamicObject(r.spec.label, name, cache[r.spec.kind].transformed(x, y, yaw), (x, y, h / 2)))
            shadow = self._shadow(max(r.spec.radius_m, r.spec.width_m / 2) + 0.03)
            out.append(DynamicObject("", f"{name}/shadow", shadow.transformed(x, y, 0.0), (x, y, 0.0)))
        for name, hm in self.humans.items():
            x, y, hd, angles = self.human_state(name)
            key = (round(x, 4), round(y, 4), round(hd, 4), angles)
            cached = self._human_face_cache.get(name)
            if cached is None or cached[0] != key:
                faces = human_faces(angles, x, y, hd, 0, shirt=hm.entry.shirt, trousers=hm.entry.trousers, dims=hm.dims)
                self._human_face_cache[name] = cached = (key, faces)
            out.append(DynamicObject("person", name, cached[1], (x, y, hm.dims.hip_z)))
            out.append(DynamicObject("", f"{name}/shadow", self._shadow(0.3).transformed(x, y, 0.0), (x, y, 0.0)))
        return out

    def _shadow(self, radius: float):
        from sim_bridge.models import shadow_faces

        cache = self.__dict__.setdefault("_shadows", {})
        if radius not in cache:
            cache[radius] = shadow_faces(0.0, 0.0, radius)
        return cache[radius]

    def render_camera(self, robot: str, want_truth_depth: bool = False):
        """Render ``robot``'s camera now -> ``sim_bridge.render.CameraFrame`` (deterministic per seed and frame)."""
        r = self.robots[robot]
        rend = self._renderer(robot)
        r.frames += 1
        rng = np.random.default_rng([self.seed, r.index, r.frames, 17])
        return rend.render(self.true_pose(robot), self.dynamic_objects(exclude=robot), rng,
                           want_truth_depth=want_truth_depth, want_depth=r.camera.has_depth)

    def landmarks(self, robot: str, frame=None, noise=None) -> list[tuple[str, np.ndarray]]:
        """MediaPipe-style (33, 4) landmarks of each human ``robot``'s camera sees.

        ``frame`` (a CameraFrame rendered with ``want_truth_depth=True``) enables the
        occlusion test; ``noise`` defaults to the scenario's ``landmark_noise``. Where MediaPipe
        would find nobody (:mod:`sim_bridge.landmark_envelope`) she is left out, and the rule
        that lost her is counted in ``landmark_misses[robot]``.
        """
        from sim_bridge.render import LandmarkNoise, project_landmarks

        r = self.robots[robot]
        if noise is None:
            noise = LandmarkNoise(**self.scenario.landmark_noise)
        info = r.camera.info()
        pose = self.true_pose(robot)
        rng = np.random.default_rng([self.seed, r.index, r.frames, 23])
        depth = frame.depth_true_m if frame is not None else None
        misses = self.landmark_misses.setdefault(robot, {})
        out = []
        for name in self.humans:
            pts = project_landmarks(self.human_landmarks(name), pose, info, depth, noise, rng, misses=misses)
            if pts is not None and (pts[:, 3] > 0.5).sum() >= 8:
                out.append((name, pts))
        return out
