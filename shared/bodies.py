"""The sizes of what the robots see and avoid, per detector label: one table for the robots and the simulated world.

The package robot ranges the messenger and people from their boxes, the
track service puts a depth reading on a target's centre, the messenger
ranges the package robot from its box, the planner keeps clear of them; and
the simulator builds its models (``sim_bridge.models``, ``sim_bridge.world``,
``sim_bridge.humans``) from the same numbers, so what the robots assume and
what the world is cannot drift apart silently. A value that is the
simulated model's own dimension says so; one that was measured on the
simulator says "tuned to the simulator" and how.

======================  =========  ==========  ==========  ======================================
label                   height     footprint   near face   like
======================  =========  ==========  ==========  ======================================
``package_robot``       1.45 m     r 0.177 m   0.177 m     TurtleBot 2 with the paper's plates
``messenger``           0.26 m     0.138 x     0.069 m     TurtleBot 3 Burger
                                   0.178 m
``person``              1.75 m     r 0.25 m    0.12 m      an adult
======================  =========  ==========  ==========  ======================================

Examples
--------
>>> BODIES["messenger"].height_m, BODIES["package_robot"].footprint_radius_m
(0.26, 0.177)
>>> per_label("obstacle_radius_m")["person"]
0.25
"""

from __future__ import annotations

from dataclasses import dataclass, fields


@dataclass(frozen=True)
class Body:
    """One kind of thing a detector boxes (lengths in metres).

    Parameters
    ----------
    label : str
        The detector label.
    height_m : float
        Floor to top: box-size ranging (``shared.box_ranging``) and the simulated model's height.
    length_m, width_m : float
        Footprint along and across its heading (the simulator's physics and models).
    footprint_radius_m : float
        A round footprint's radius; 0 for a box footprint (``length_m`` x ``width_m``).
    near_surface_m : float
        From the face the camera sees to the centre, head-on: box ranging adds it along the viewing ray.
    depth_offset_m : float
        From where the track service's box-depth median lands to the centre (``services.track.ground``).
    box_width_m : float
        Width its detection box spans, for ranging by box width when both its top and bottom are cut.
    obstacle_radius_m : float
        Radius the planner keeps clear of (``services.plan``).
    """

    label: str
    height_m: float
    length_m: float
    width_m: float
    footprint_radius_m: float
    near_surface_m: float
    depth_offset_m: float
    box_width_m: float
    obstacle_radius_m: float


PACKAGE_ROBOT = Body(
    label="package_robot",
    height_m=1.45,  # the simulated model's height: a TurtleBot 2 with the paper's plates and a package on top
    length_m=0.354,  # the simulated model's: a Kobuki base, 0.354 m across
    width_m=0.354,
    footprint_radius_m=0.177,  # the simulated model's footprint radius
    near_surface_m=0.177,  # its radius: the base's round edge faces the camera
    depth_offset_m=0.177,  # its radius, as for box ranging
    box_width_m=0.354,  # the simulated model's base diameter
    obstacle_radius_m=0.18,  # its radius, rounded up
)

MESSENGER = Body(
    label="messenger",
    height_m=0.26,  # the simulated model's height: a TurtleBot 3 Burger with its lidar and camera plate
    length_m=0.138,  # the simulated model's footprint: 0.138 m long ...
    width_m=0.178,  # ... and 0.178 m wide over the wheels
    footprint_radius_m=0.0,  # a box footprint
    near_surface_m=0.069,  # the simulated model's: half its 0.138 m length (head-on; 0.089 m side-on)
    # Tuned to the simulator: the median depth of the box's inner region also takes the lidar and mast, nearer
    # the centre than the front face, so the half-length (0.069 m) would overshoot; 0.06 m puts the estimate on
    # the centre of the simulated messenger within 1-2 cm at 1-4 m (``python -m sim_bridge.checks.track_depth_report``:
    # mean error 0.7 cm with 0.06 m against 1.4 cm with 0.069 m).
    depth_offset_m=0.06,
    box_width_m=0.16,  # between the simulated model's body (0.138 m) and its width over the wheels (0.178 m)
    obstacle_radius_m=0.12,  # half its footprint's diagonal (0.113 m) and a little margin
)

PERSON = Body(
    label="person",
    height_m=1.75,  # an adult; the simulated humans' default height (sim_bridge.humans.BodyDims)
    length_m=0.5,  # the simulated humans' round footprint (sim_bridge.humans.BodyDims.collision_radius) ...
    width_m=0.5,
    footprint_radius_m=0.25,  # ... of this radius
    near_surface_m=0.12,  # a little over half a torso's depth (the simulated humans' torso is 0.22 m deep)
    depth_offset_m=0.12,  # the same, for a depth reading on the chest
    box_width_m=0.45,  # an adult's shoulders, arms hanging at the sides
    obstacle_radius_m=0.25,  # the simulated humans' footprint radius
)

#: Per detector label.
BODIES: dict[str, Body] = {body.label: body for body in (PACKAGE_ROBOT, MESSENGER, PERSON)}

_SIZES = tuple(f.name for f in fields(Body) if f.name != "label")


def per_label(size: str) -> dict[str, float]:
    """One size of every body as a new ``{label: value}`` dict (for per-label parameter defaults).

    ``size`` is a field of :class:`Body` (e.g. ``"height_m"``); ValueError for any other.
    """
    if size not in _SIZES:
        raise ValueError(f"unknown body size {size!r}: not one of {', '.join(_SIZES)}")
    return {label: getattr(body, size) for label, body in BODIES.items()}
