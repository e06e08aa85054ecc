"""What the package robot's behaviour decides with, and what one decision is: its states, parameters and output.

:class:`BehaviourParams` holds every threshold, gain and per-label size
(the sizes from :mod:`shared.bodies`) of
:class:`services.plan.behaviour.Behaviour` (and the confidences of
:class:`services.plan.messenger_behaviour.MessengerBehaviour`);
:class:`Decision` is what one tick of either produces. Both are imported
from :mod:`services.plan.behaviour` too.

Examples
--------
>>> p = BehaviourParams()
>>> p.follow_messenger.set_distance_m, p.target_height_m["messenger"], RECEIVING
(2.5, 0.26, 'receiving_gesture')
>>> Decision(CmdVel(), BehaviourState(state=IDLE)).in_control
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from shared.bodies import per_label
from shared.messages import BehaviourState, CmdVel

from .follow import FollowParams
from .navigate import NavParams
from .scan_obstacles import ScanObstacleParams

#: The package robot's states (:attr:`shared.messages.BehaviourState.STATES`).
IDLE, WATCHING, RECEIVING, GOING, FOLLOW_MESSENGER, FOLLOW_HUMAN, STOPPED = (
    "idle", "watching", "receiving_gesture", "going_to_goal", "following_messenger", "following_human", "stopped")


@dataclass(frozen=True)
class BehaviourParams:
    """Everything the state machine needs to decide."""

    nav: NavParams = field(default_factory=NavParams)
    scan_obstacles: ScanObstacleParams = field(default_factory=ScanObstacleParams)  # its lidar's, while it drives
    # 2.5 m: the distance it watches gestures from (the messenger's stand-off), so a messenger it follows can
    # draw its next gesture where it is, and the messenger's camera still sees a person beside the package robot.
    # It does not back away from a nearer messenger: the messenger comes up to it on purpose, to gesture (the
    # two would chase each other across the floor).
    follow_messenger: FollowParams = field(default_factory=lambda: FollowParams(set_distance_m=2.5))
    # 4.5 m: MediaPipe finds a person only with her face in frame (docs/pose/envelope.json), and the
    # down-tilted camera (0.9 m high, 15 deg down) has the face of a 1.75 m person in view from 3.6 m on, of a
    # 1.9 m one from 4.25 m on (sim_bridge.landmark_envelope); 0.25 m more is slack for the follow's error. So
    # the person being followed can still be read (a crossed-arms stop), and her feet stay in view too, so box
    # ranging without depth still works. It backs off (slowly) from a person nearer than that, so after
    # overshooting her stop, or when she steps closer, she gets her room back and stays readable.
    follow_human: FollowParams = field(default_factory=lambda: FollowParams(set_distance_m=4.5, max_reverse_m_s=0.2))
    messenger_labels: tuple[str, ...] = ("messenger",)
    human_labels: tuple[str, ...] = ("person",)
    # per label [m]: footprint radius of tracked things, for obstacle avoidance (shared.bodies)
    obstacle_radius_m: dict[str, float] = field(default_factory=lambda: per_label("obstacle_radius_m"))
    default_obstacle_radius_m: float = 0.25  # [m] for other labels
    start_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)  # map pose [m, m, rad] of the odometry origin
    min_shape_confidence: float = 0.5  # classifications below this are ignored
    min_command_confidence: float = 0.5  # human commands below this are ignored...
    min_stop_confidence: float = 0.2  # ...except stop, which errs on the safe side
    watch_timeout_s: float = 5.0  # [s] watching without seeing the messenger: back to idle
    # Idle and no messenger seen this long: look round for it (a full turn on the spot, then a pause). The
    # messenger searches too, and comes to it; the package robot carries the package, so it only turns.
    search_after_s: float = 6.0  # [s]
    search_rate_rad_s: float = 0.5  # [rad/s] (a full turn in 12.6 s: the 10-15 Hz detector sees each bearing)
    search_pause_s: float = 20.0  # [s] still between turns (a messenger on its way is easier to see)
    gesture_speed_m_s: float = 0.03  # [m/s] a tracked messenger this fast is drawing
    # [s] receiving with no classification this long after the messenger last moved: back to watching (counted
    # from its last motion, so a long approach does not use it up and turn this robot to square up mid-shape)
    gesture_timeout_s: float = 90.0
    goal_wait_s: float = 15.0  # [s] after a triangle, wait this long for its goal
    track_timeout_s: float = 0.5  # [s] a track older than this is not used
    follow_lost_s: float = 10.0  # [s] follow target lost this long: back to watching
    # [rad] meanwhile it turns (at search_rate_rad_s) to where it last saw one, until this near that heading
    follow_turn_tolerance_rad: float = math.radians(10.0)
    # [m] a follow command the safety check slowed, with the target this much beyond the set distance: DWA steers
    # round what is in the way instead
    follow_detour_m: float = 0.3
    follow_replan_s: float = 1.0  # [s] a route round an obstacle to a follow target is kept this long
    follow_replan_moved_m: float = 0.3  # [m] and replanned sooner when the target moved this far
    # [m] that route ends at the free place nearest the target within this (she may stand nearer a shelf than the
    # robot's inflated footprint may)
    follow_goal_snap_m: float = 1.0
    # [m] a follow target whose centre is nearer a mapped wall or shelf than this stands inside it: the detector's
    # false person on a shelf's face, held at 3 m while she walked away (development seed depot 476). A person's
    # centre keeps her radius (0.25 m) from a wall, a robot's its own.
    follow_min_clearance_m: float = 0.1
    follow_same_bearing_rad: float = math.radians(5.0)  # [rad] a box this near such a track's bearing is it
    odom_timeout_s: float = 0.5  # [s] odometry older than this: no motion
    velocity_smoothing: float = 0.5  # weight of the newest finite-difference target velocity (0..1]
    association_gate_m: float = 0.8  # [m] a track this close to a known one of the same label updates it
    max_target_speed_m_s: float = 3.0  # [m/s] velocity estimates are clamped to this (people, robots)
    max_tracks_per_label: int = 16  # bound on remembered tracks
    # Box ranging, per label [m] (shared.bodies: the simulated models' sizes): height of what the detector boxes,
    # distance from its visible near surface to its centre, width across its box.
    target_height_m: dict[str, float] = field(default_factory=lambda: per_label("height_m"))
    near_surface_m: dict[str, float] = field(default_factory=lambda: per_label("near_surface_m"))
    target_width_m: dict[str, float] = field(default_factory=lambda: per_label("box_width_m"))
    min_box_score: float = 0.5  # detections below this score are not followed
    # Commands this robot takes from a human directly; ``stop`` is always obeyed and cannot be left out.
    # A package robot that should take its goals only from the messenger uses ("follow_me", "follow_messenger").
    human_commands: tuple[str, ...] = ("go_to", "follow_me", "follow_messenger")
    # After a goal, turn in place towards where the messenger was last seen, so its next gesture is in view.
    face_messenger: bool = True
    face_tolerance_rad: float = math.radians(10.0)  # [rad] facing its last seen spot this well is enough
    # While watching or receiving, turn to keep a tracked messenger within this bearing (its gestures span
    # about +-5 deg at 2.5 m, so a drawing messenger never makes it turn).
    keep_in_view_rad: float = math.radians(15.0)  # [rad]
    messenger_gate_m: float = 1.5  # [m] while turning back, detections farther than this from its last spot are ignored
    head_on_tolerance_rad: float = math.radians(1.0)  # [rad] squared up to a messenger at rest this well
    head_on_range_m: float = 4.0  # [m] only a messenger at rest this near is about to draw
    head_on_moved_m: float = 1.0  # [m] a messenger this far from where it was squared up to left (gestures are smaller)
    # [s] after a gesture is read, a messenger moving off is not coming to gesture again: after a square it
    # steps aside out of this robot's way and turns back (services.dance.clear_way: 0.8 m, about 8 s at its
    # 0.22 m/s), while a new gesture needs a new human command and an approach first
    came_to_gesture_after_s: float = 15.0
    face_rate_rad_s: float = 0.8  # [rad/s] top turn rate while facing it


@dataclass
class Decision:
    """What one tick produces.

    ``cmd`` is only to be published when ``in_control``: while the robot
    drives (going to a goal, following), is stopped (the emergency stop is
    repeated every tick), or on the first tick after either (one zero
    command). In the other states this service leaves the base alone, so it
    never fights another publisher of the same robot's cmd_vel (the
    messenger's dance service); the base stops by itself 0.5 s after the
    last command anyway.
    """

    cmd: CmdVel
    state: BehaviourState
    in_control: bool = True
