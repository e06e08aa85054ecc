"""The messenger's rendezvous settings (:class:`RendezvousParams`) and its base's limits, apart from the
:class:`~services.dance.rendezvous.Rendezvous` that uses them, as :mod:`services.plan.behaviour_params` is for the
package robot."""

from __future__ import annotations

import math
from dataclasses import dataclass

from services.plan.dwa import RobotLimits
from services.plan.scan_obstacles import ScanObstacleParams
from shared.bodies import BODIES

__all__ = ["MESSENGER_LIMITS", "RendezvousParams"]

#: The messenger's base: a TurtleBot 3 Burger's datasheet speeds, its footprint from :mod:`shared.bodies`.
MESSENGER_LIMITS = RobotLimits(max_linear_m_s=0.22, max_angular_rad_s=2.0, linear_accel_m_s2=1.0,
                               angular_accel_rad_s2=4.0, radius_m=BODIES["messenger"].obstacle_radius_m)


@dataclass(frozen=True)
class RendezvousParams:
    """How the messenger comes to the package robot (units in the names)."""

    standoff_m: float = 2.5  # [m] centre to centre, where it gestures from (GestureApproachParams.standoff_m)
    # [m] seen this near, with a clear line to it: the box approach alone brings it in (no detour needed)
    direct_m: float = 3.3
    spot_step_deg: float = 10.0  # [deg] candidate spots round the package robot, this far apart
    # [m] wall clearance at the spot: the shapes' 0.4 m sides drawn round it, and the messenger's own size
    gesture_room_m: float = 0.45
    sight_clear_m: float = 0.12  # [m] no wall nearer than this to the straight line from the spot to it
    respot_m: float = 0.5  # [m] its estimated place moved this far: choose the spot again
    lost_s: float = 3.0  # [s] unseen this long at the spot (turned towards it): it is not there, search
    search_rate_rad_s: float = 0.5  # [rad/s] turning on the spot while searching
    search_move_m: float = 2.5  # [m] after a full turn without a sighting, drive this far before the next
    search_timeout_s: float = 180.0  # [s] searched this long: say so, forget where it searched, start again
    face_tol_rad: float = math.radians(8.0)  # [rad] facing its last known place
    package_radius_m: float = BODIES["package_robot"].obstacle_radius_m  # [m] kept clear of while driving
    package_face_m: float = BODIES["package_robot"].near_surface_m  # [m] its centre behind the face ranged
    # [m] a sighting whose centre or near face is nearer a wall than this (or off the map) is not believed
    sighting_clear_m: float = 0.1
    sight_through_m: float = 0.03  # [m] the line to a sighting's face passes a wall this near: it lies behind it
    # [m] a sighting that is not free (above) is looked for this much nearer along its bearing, in steps (the box
    # of a package robot parked against furniture reads 0.4-0.7 m long: development seeds 443 and 331)
    pull_back_m: float = 0.8
    pull_back_step_m: float = 0.05
    # [m] where it is pulled back to, its centre this far from the furniture: its footprint (0.177 m) clear, less
    # a map cell's rounding
    stand_clear_m: float = 0.15
    # a place is believed once this many sightings within ``sightings_s`` agree within ``sightings_agree_m`` (one
    # false detection of something else must not send the messenger across the hall)
    sightings_needed: int = 3
    sightings_s: float = 1.5  # [s]
    sightings_agree_m: float = 0.6  # [m]
    search_radius_m: float = 6.0  # [m] search moves stay this near where the search began, while they can
    person_clear_m: float = 0.9  # [m] a spot this near a person is hers: she would stand in the way of the gesture
    person_sight_m: float = 0.4  # [m] a person this near the line of sight blocks it
    person_memory_s: float = 10.0  # [s] a person seen stands where she was seen for this long
    person_radius_m: float = BODIES["person"].obstacle_radius_m  # [m]
    # [m] the disc of each scan return off the map (the package robot's, for the same reasons)
    scan_point_radius_m: float = ScanObstacleParams().radius_m
    spot_near_m: float = 0.8  # [m] already this near the best spot (and seen): align from here, no detour
    align_timeout_s: float = 40.0  # [s] aligning this long without settling (blocked, or not what it seems): respot
    # [m] with ``follows_person``: the person it follows stands this near the package robot (it keeps 3 m, and
    # while it follows her, where the messenger last saw it lags a metre or two behind: 4.5 m missed her on
    # development seed 315)
    person_near_package_m: float = 6.0
    # [s] ... and stands where it saw her this long ago: she gave the messenger its command, and waits there for the
    # package robot to follow it; forgotten after 10 s (person_memory_s), she was not there to draw towards, and
    # the messenger drew its circle behind the package robot, out of its camera's view (development seed 341)
    followed_memory_s: float = 120.0
    # [m] while aligning, a box whose sighting lies farther than this from where the agreeing sightings put the
    # package robot is something else (a shelf, a person read as a robot): not aligned on
    align_agree_m: float = 1.0
    # a sighting that came to nothing sends it back to where it sent the package robot at most this often per
    # approach (a false box that keeps coming back where it looks from would otherwise hand it to and fro)
    back_to_expected_max: int = 2
    # a place it aligned on for ``align_timeout_s`` without settling is doubted for ``doubt_s``: a box within
    # ``doubt_radius_m`` of it is believed only when the lidar ranged a body there (the detector's false package
    # robots on a depot's walls and doorways come back at the same place every time it looks; development seed 413)
    doubt_s: float = 120.0  # [s]
    doubt_radius_m: float = 1.0  # [m]
    # a place it failed to align on this many times (within ``doubt_s``) is not believed even when the lidar
    # ranges a body there: an unmapped shelf or a wall's corner the detector reads as the package robot (development
    # seeds depot 461 and 474: it aligned on one for 200 s, the approach blocked by the wall behind it)
    doubt_failures: int = 2
    # [m] a package robot's box this near where it saw a person lately (person_memory_s) is that person: boxed as
    # a package robot she ranges short by their heights' ratio (1.45 / 1.75 m), and the human who had just given
    # the messenger its command was believed 0.8 m from where she stood (development seed 454; the lidar ranges
    # her body as it would the robot's). The package robot keeps 3 m from the person it follows.
    person_box_apart_m: float = 0.9
