"""Local planning: the Dynamic Window Approach (Fox, Burgard & Thrun 1997), vectorised.

Each control step samples (v, w) pairs from the *dynamic window*: the
velocities the robot can reach within one control period from its current
(v, w) under its acceleration limits, clipped to its velocity limits. Every
pair is rolled out as a constant-velocity arc over a short horizon, all at
once with numpy (samples x time steps). A rollout is admissible when it
keeps the robot's edge at least ``min_clearance_m`` from

* map obstacles: one lookup per point in the costmap's precomputed
  clearance field (a distance transform), and
* dynamic obstacles (tracked robots and people): discs, optionally moving at
  constant velocity over the horizon.

The horizon is at least the braking time at full speed, so an admissible
arc can always be braked to a stop along it. Among admissible pairs the
lowest weighted cost wins: heading to a carrot point on the global path,
distance from the arc's end to the carrot (goal term), distance from the
global path (path term), closeness to obstacles, and slowness.

Also here: :class:`RobotLimits` (the robot's own velocity, acceleration and
emergency-braking limits) and :func:`unicycle_step`, the base model used to
simulate it in tests.

Examples
--------
>>> import numpy as np
>>> from shared.maps import OccupancyMap
>>> from services.plan.costmap import build_costmap
>>> cm = build_costmap(OccupancyMap(np.zeros((40, 80), dtype=np.int8), resolution=0.05))
>>> out = dwa_step(DWAState(x=0.5, y=1.0, yaw=0.0, v=0.3, w=0.0), (3.5, 1.0), None, cm)
>>> out.status, out.v > 0.3, abs(out.w) < 0.2
('ok', True, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .costmap import Costmap


@dataclass(frozen=True)
class RobotLimits:
    """A differential-drive robot's own limits.

    The emergency deceleration is what the base applies on an emergency
    stop: from full speed (0.7 m/s) at 4 m/s^2 it stands still in 0.175 s,
    inside the 0.2 s the stop requirement allows (which needs >= 3.5 m/s^2).
    """

    max_linear_m_s: float = 0.7  # [m/s] forward
    # [m/s] most negative speed the planner drives on its own; 0: DWA never reverses (the camera faces forward).
    # Following may still back off slowly from a target that came too close (FollowParams.max_reverse_m_s).
    min_linear_m_s: float = 0.0
    max_angular_rad_s: float = 2.0  # [rad/s]
    linear_accel_m_s2: float = 1.0  # [m/s^2] normal acceleration and braking
    angular_accel_rad_s2: float = 3.0  # [rad/s^2] (the package robot, a TurtleBot 2, as simulated)
    estop_decel_m_s2: float = 4.0  # [m/s^2] emergency braking (stop command)
    estop_angular_decel_rad_s2: float = 12.0  # [rad/s^2]
    radius_m: float = 0.18  # [m] footprint circle

    def __post_init__(self) -> None:
        for name in ("max_linear_m_s", "max_angular_rad_s", "linear_accel_m_s2", "angular_accel_rad_s2",
                     "estop_decel_m_s2", "estop_angular_decel_rad_s2", "radius_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"RobotLimits.{name} must be > 0, got {value}")
        if not (math.isfinite(self.min_linear_m_s) and self.min_linear_m_s <= 0):
            raise ValueError("RobotLimits.min_linear_m_s must be <= 0")

    def stop_time_s(self, speed_m_s: float | None = None) -> float:
        """Time [s] an emergency stop takes from ``speed_m_s`` (default: full speed)."""
        speed = self.max_linear_m_s if speed_m_s is None else abs(speed_m_s)
        return speed / self.estop_decel_m_s2


@dataclass(frozen=True)
class DWAParams:
    """Sampling, horizon and cost weights of the DWA."""

    period_s: float = 0.1  # [s] control period: the window is what the robot reaches in this time
    horizon_s: float = 1.5  # [s] rollout length; must cover braking from full speed
    rollout_step_s: float = 0.05  # [s] time between collision-checked points
    n_linear: int = 11  # samples of v in the window
    n_angular: int = 21  # samples of w in the window
    min_clearance_m: float = 0.03  # [m] robot edge to obstacle, kept over the whole rollout
    lookahead_m: float = 1.3  # [m] carrot distance along the global path at full speed (beyond v_max * horizon)
    min_lookahead_m: float = 0.4  # [m] carrot distance when slow: the carrot moves in with speed, so a slow
    #                               robot squeezing past an obstacle aims at the path next to it, not beyond it
    path_window: int = 120  # path points considered around the robot (bounds the path term's cost)
    weight_heading: float = 0.6  # heading error to the carrot at the rollout's end [per pi rad]
    weight_goal: float = 1.0  # distance from the rollout's end to the carrot [per v_max*horizon m]
    weight_path: float = 0.8  # distance from the rollout's end to the global path [per v_max*horizon m]
    weight_clearance: float = 0.3  # 1 - clearance/clearance_cap
    weight_speed: float = 0.4  # 1 - v/v_max
    clearance_cap_m: float = 0.5  # [m] clearance beyond this earns nothing more


@dataclass
class DWAState:
    """The robot's pose in the map frame and its current velocities."""

    x: float  # [m]
    y: float  # [m]
    yaw: float  # [rad]
    v: float = 0.0  # [m/s]
    w: float = 0.0  # [rad/s]


@dataclass
class DWAResult:
    """One DWA decision."""

    v: float  # [m/s] command
    w: float  # [rad/s] command
    status: str  # "ok", or "blocked" (no admissible velocity: braking at the emergency rate)
    n_admissible: int = 0
    n_samples: int = 0
    cost: float = math.inf
    trajectory: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (K, 2) [m] chosen rollout


def dynamic_window(v: float, w: float, limits: RobotLimits, params: DWAParams) -> tuple[np.ndarray, np.ndarray]:
    """The sampled (v, w) grid [m/s], [rad/s] reachable within one period, as flat arrays.

    The current velocities and a straight (w = 0) line are always among the samples when reachable.
    """
    dv = limits.linear_accel_m_s2 * params.period_s
    dw = limits.angular_accel_rad_s2 * params.period_s
    v_lo, v_hi = max(limits.min_linear_m_s, v - dv), min(limits.max_linear_m_s, v + dv)
    w_lo, w_hi = max(-limits.max_angular_rad_s, w - dw), min(limits.max_angular_rad_s, w + dw)
    if v_lo > v_hi:  # moving faster than allowed (e.g. after a limit change): brake
        v_lo = v_hi = float(np.clip(v - dv, limits.min_linear_m_s, limits.max_linear_m_s))
    if w_lo > w_hi:
        w_lo = w_hi = float(np.clip(w, -limits.max_angular_rad_s, limits.max_angular_rad_s))
    vs = np.linspace(v_lo, v_hi, params.n_linear)
    ws = np.linspace(w_lo, w_hi, params.n_angular)
    extra_w = [x for x in (0.0, w) if w_lo <= x <= w_hi]
    ws = np.unique(np.concatenate([ws, extra_w]))
    vs = np.unique(np.concatenate([vs, [x for x in (0.0, v) if v_lo <= x <= v_hi]]))
    vv, ww = np.meshgrid(vs, ws, indexing="ij")
    return vv.ravel(), ww.ravel()


def rollout(x: float, y: float, yaw: float, v: np.ndarray, w: np.ndarray, times: np.ndarray):
    """Constant-(v, w) arcs from (x, y, yaw): arrays (S, K) of x, y, yaw at ``times`` [s] (exact, not Euler)."""
    v = np.asarray(v, dtype=float)[:, None]
    w = np.asarray(w, dtype=float)[:, None]
    t = np.asarray(times, dtype=float)[None, :]
    yaw_t = yaw + w * t
    straight = np.abs(w) < 1e-6
    w_safe = np.where(straight, 1.0, w)
    xs = np.where(straight, x + v * t * math.cos(yaw), x + v / w_safe * (np.sin(yaw_t) - math.sin(yaw)))
    ys = np.where(straight, y + v * t * math.sin(yaw), y - v / w_safe * (np.cos(yaw_t) - math.cos(yaw)))
    return xs, ys, yaw_t


def _as_obstacles(dynamic) -> np.ndarray:
    """Dynamic obstacles as an (M, 5) array: x, y, radius [m], vx, vy [m/s]."""
    if dynamic is None:
        return np.zeros((0, 5))
    arr = np.asarray(dynamic, dtype=float)
    if arr.size == 0:
        return np.zeros((0, 5))
    if arr.ndim != 2 or arr.shape[1] not in (3, 5):
        raise ValueError(f"dynamic obstacles must be (M, 3) [x, y, r] or (M, 5) [x, y, r, vx, vy], got {arr.shape}")
    if arr.shape[1] == 3:
        arr = np.concatenate([arr, np.zeros((len(arr), 2))], axis=1)
    return arr[np.all(np.isfinite(arr), axis=1)]


def carrot_point(path: np.ndarray, x: float, y: float, lookahead_m: float, window: int) -> tuple[np.ndarray, int]:
    """The path point ``lookahead_m`` of arc length past the path point nearest (x, y), and that nearest index.

    The nearest point is searched only in the first ``window`` points so a
    path that loops back past the robot is not short-cut.
    """
    head = path[: max(window, 1)]
    nearest = int(np.argmin(np.hypot(head[:, 0] - x, head[:, 1] - y)))
    seg = np.hypot(*np.diff(path[nearest:], axis=0).T) if len(path) - nearest > 1 else np.zeros(0)
    along = np.concatenate([[0.0], np.cumsum(seg)])
    k = nearest + int(np.searchsorted(along, lookahead_m))
    return path[min(k, len(path) - 1)], nearest


def _horizon_s(limits: RobotLimits, params: DWAParams) -> float:
    """Rollout length [s]: the configured horizon, but never shorter than braking from full speed."""
    return max(params.horizon_s, limits.max_linear_m_s / limits.linear_accel_m_s2)


def _rollouts_checked(state: DWAState, vs: np.ndarray, ws: np.ndarray, costmap: Costmap | None,
                      obstacles: np.ndarray, limits: RobotLimits, params: DWAParams):
    """Roll out (vs, ws) and check them: returns xs, ys, yaws (S, K), min clearance (S,) [m], admissible (S,)."""
    horizon = _horizon_s(limits, params)
    n_steps = max(int(math.ceil(horizon / params.rollout_step_s)), 1)
    times = np.arange(1, n_steps + 1) * (horizon / n_steps)
    xs, ys, yaws = rollout(state.x, state.y, state.yaw, vs, ws, times)
    # Robot-edge clearance along every rollout [m], map obstacles then dynamic ones.
    if costmap is not None:
        clear = costmap.clearance_at(xs, ys) - limits.radius_m
        clear_now = float(costmap.clearance_at(state.x, state.y)) - limits.radius_m
    else:
        clear = np.full(xs.shape, np.inf)
        clear_now = math.inf
    if len(obstacles):
        ox = obstacles[:, 0, None, None] + obstacles[:, 3, None, None] * times[None, None, :]
        oy = obstacles[:, 1, None, None] + obstacles[:, 4, None, None] * times[None, None, :]
        d = np.hypot(xs[None] - ox, ys[None] - oy) - obstacles[:, 2, None, None] - limits.radius_m
        clear = np.minimum(clear, d.min(axis=0))
        d_now = np.hypot(state.x - obstacles[:, 0], state.y - obstacles[:, 1]) - obstacles[:, 2] - limits.radius_m
        clear_now = min(clear_now, float(d_now.min()))
    min_clear = clear.min(axis=1)
    # Inside the margin already (e.g. a person stepped close): only rollouts that do not get closer.
    floor = min(params.min_clearance_m, clear_now - 1e-3)
    admissible = min_clear > floor
    if floor < params.min_clearance_m:
        admissible &= clear[:, -1] >= clear_now - 1e-3
    return xs, ys, yaws, min_clear, admissible


def dwa_step(state: DWAState, goal_xy: tuple[float, float], path: np.ndarray | None, costmap: Costmap | None,
             dynamic=None, limits: RobotLimits | None = None, params: DWAParams | None = None) -> DWAResult:
    """Choose the next (v, w) command.

    Parameters
    ----------
    state : DWAState
        Pose [m, rad] in the map frame and current velocities [m/s, rad/s].
    goal_xy : (x, y) [m]
        Final goal; used as the carrot when there is no path.
    path : (N, 2) array [m] or None
        Global path (e.g. from A*), from the robot towards the goal. Only
        the part from the point nearest the robot on is used.
    costmap : Costmap
        Static map; its ``clearance_m`` field gives distance to map obstacles.
    dynamic : (M, 3) or (M, 5) array, optional
        Tracked robots/people: x, y, radius [m] (+ vx, vy [m/s]); non-finite rows are ignored.
    limits, params : RobotLimits, DWAParams

    Returns
    -------
    DWAResult
        ``status == "blocked"`` when no sampled velocity is admissible; the
        command is then maximal braking straight ahead.
    """
    limits = limits or RobotLimits()
    params = params or DWAParams()
    obstacles = _as_obstacles(dynamic)
    vs, ws = dynamic_window(state.v, state.w, limits, params)
    xs, ys, yaws, min_clear, admissible = _rollouts_checked(state, vs, ws, costmap, obstacles, limits, params)
    n = len(vs)
    if not admissible.any():
        v = max(0.0, state.v - limits.estop_decel_m_s2 * params.period_s) if state.v >= 0 else \
            min(0.0, state.v + limits.estop_decel_m_s2 * params.period_s)
        return DWAResult(v=v, w=0.0, status="blocked", n_admissible=0, n_samples=n)

    if path is not None and len(path) > 0:
        path = np.asarray(path, dtype=float)
        horizon = _horizon_s(limits, params)
        lookahead = min(params.lookahead_m, max(params.min_lookahead_m, abs(state.v) * horizon + 0.25))
        carrot, nearest = carrot_point(path, state.x, state.y, lookahead, params.path_window)
        local = path[nearest: nearest + params.path_window]
    else:
        carrot = np.asarray(goal_xy, dtype=float)
        local = carrot[None, :]
    ex, ey, eyaw = xs[:, -1], ys[:, -1], yaws[:, -1]
    horizon = _horizon_s(limits, params)
    scale = max(limits.max_linear_m_s * horizon, 1e-6)
    heading = np.abs(np.angle(np.exp(1j * (np.arctan2(carrot[1] - ey, carrot[0] - ex) - eyaw)))) / math.pi
    to_carrot = np.hypot(carrot[0] - ex, carrot[1] - ey) / scale
    off_path = np.min(np.hypot(ex[:, None] - local[None, :, 0], ey[:, None] - local[None, :, 1]), axis=1) / scale
    closeness = 1.0 - np.clip(min_clear, 0.0, params.clearance_cap_m) / params.clearance_cap_m
    slowness = 1.0 - vs / limits.max_linear_m_s
    cost = (params.weight_heading * heading + params.weight_goal * to_carrot + params.weight_path * off_path
            + params.weight_clearance * closeness + params.weight_speed * slowness)
    cost = np.where(admissible, cost, np.inf)
    best = int(np.argmin(cost))
    return DWAResult(v=float(vs[best]), w=float(ws[best]), status="ok", n_admissible=int(admissible.sum()),
                     n_samples=n, cost=float(cost[best]), trajectory=np.stack([xs[best], ys[best]], axis=1))


def unicycle_step(state: DWAState, v_cmd: float, w_cmd: float, dt: float, limits: RobotLimits | None = None,
                  emergency: bool = False) -> DWAState:
    """Advance a differential-drive base by ``dt`` [s] towards the commanded (v, w).

    The base slews its velocities at the normal acceleration limits, or at
    the emergency ones when ``emergency`` is set (an e-stop), clamps them to
    the velocity limits, then moves along the exact arc. The returned state
    is new; the input is not changed.
    """
    limits = limits or RobotLimits()
    a_v = limits.estop_decel_m_s2 if emergency else limits.linear_accel_m_s2
    a_w = limits.estop_angular_decel_rad_s2 if emergency else limits.angular_accel_rad_s2
    v_target = float(np.clip(v_cmd, limits.min_linear_m_s, limits.max_linear_m_s))
    w_target = float(np.clip(w_cmd, -limits.max_angular_rad_s, limits.max_angular_rad_s))
    v = state.v + float(np.clip(v_target - state.v, -a_v * dt, a_v * dt))
    w = state.w + float(np.clip(w_target - state.w, -a_w * dt, a_w * dt))
    # Integrate with the mean velocity over the step (exact for a linear ramp in v at constant w).
    xs, ys, yaws = rollout(state.x, state.y, state.yaw, np.array([(state.v + v) / 2]), np.array([(state.w + w) / 2]),
                           np.array([dt]))
    return DWAState(x=float(xs[0, 0]), y=float(ys[0, 0]), yaw=float(math.remainder(yaws[0, 0], 2 * math.pi)), v=v, w=w)


def safe_command(state: DWAState, v: float, w: float, costmap: Costmap | None, dynamic=None,
                 limits: RobotLimits | None = None, params: DWAParams | None = None) -> tuple[float, float, bool]:
    """Check one command (e.g. from a P-controller) the way DWA checks its samples.

    Returns (v, w, ok): the command unchanged if its rollout keeps the
    clearance; otherwise turning on the spot if that is admissible, else
    (0, 0); ``ok`` is False when it was changed. Without a costmap only the
    dynamic obstacles are checked.
    """
    limits = limits or RobotLimits()
    params = params or DWAParams()
    obstacles = _as_obstacles(dynamic)
    *_, ok = _rollouts_checked(state, np.array([v, 0.0]), np.array([w, w]), costmap, obstacles, limits, params)
    if ok[0]:
        return float(v), float(w), True
    if ok[1]:
        return 0.0, float(w), False
    return 0.0, 0.0, False
