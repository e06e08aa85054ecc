"""The body table (shared.bodies) is the simulated world's, and the robots' defaults come from it.

The sizes are measured on what the simulator builds (the rendered models'
faces, the physics footprints, the simulated humans), so a model made taller
or wider without the table, or the other way round, fails here.
"""

from __future__ import annotations

import numpy as np
import pytest

from services.dance.approach import GestureApproachParams
from services.plan.behaviour import BehaviourParams
from services.track.ground import GroundParams
from shared.bodies import BODIES, MESSENGER, PACKAGE_ROBOT, PERSON, per_label
from sim_bridge import humans, models, world

KIND_OF_LABEL = {"package_robot": "package", "messenger": "messenger"}  # sim_bridge's robot kinds


def extents(kind: str) -> tuple[float, float, float, float]:
    """(height, length, width, largest distance from the centre in the floor plane) of a simulated robot [m]."""
    v = models.robot_faces(kind).verts.reshape(-1, 3)
    return float(v[:, 2].max()), float(np.ptp(v[:, 0])), float(np.ptp(v[:, 1])), float(np.hypot(v[:, 0], v[:, 1]).max())



@pytest.mark.parametrize("label", sorted(KIND_OF_LABEL))
def test_simulated_robots_are_the_table_s_bodies(label):
    body, kind = BODIES[label], KIND_OF_LABEL[label]
    spec = world.ROBOT_KINDS[kind]
    assert (spec.label, spec.radius_m, spec.length_m, spec.width_m) == (
        body.label, body.footprint_radius_m, body.length_m, body.width_m)  # the physics footprint
    height, length, width, reach = extents(kind)
    assert height == pytest.approx(body.height_m, abs=1e-9)  # the rendered model's top
    # the rendered footprint, within its few-millimetre trims (a bumper band sticks out 2 mm)
    assert length == pytest.approx(body.length_m, abs=0.005) and width == pytest.approx(body.width_m, abs=0.005)
    if body.footprint_radius_m:
        assert reach == pytest.approx(body.footprint_radius_m, abs=0.003)


def test_near_surfaces_are_the_models_half_depths():
    assert PACKAGE_ROBOT.near_surface_m == PACKAGE_ROBOT.footprint_radius_m  # round: its radius
    assert MESSENGER.near_surface_m == pytest.approx(MESSENGER.length_m / 2)  # head-on: half its length
    assert PERSON.near_surface_m >= humans.BodyDims().torso_depth / 2  # beyond a torso's half depth ...
    assert PERSON.near_surface_m < humans.BodyDims().torso_depth  # ... within its depth


def test_simulated_humans_are_the_table_s_person():
    dims = humans.BodyDims()
    assert dims.collision_radius == PERSON.footprint_radius_m == PERSON.obstacle_radius_m
    top = float(models.human_faces("neutral", 0.0, 0.0, 0.0, obj=1).verts[..., 2].max())
    assert top == pytest.approx(PERSON.height_m, abs=0.01)


def test_the_robots_defaults_come_from_the_table():
    p = BehaviourParams()
    assert p.target_height_m == per_label("height_m") and p.near_surface_m == per_label("near_surface_m")
    assert p.target_width_m == per_label("box_width_m") and p.obstacle_radius_m == per_label("obstacle_radius_m")
    assert GroundParams().radius_m == per_label("depth_offset_m")
    a = GestureApproachParams()
    assert (a.target_height_m, a.target_radius_m) == (PACKAGE_ROBOT.height_m, PACKAGE_ROBOT.near_surface_m)


def test_per_label_refuses_an_unknown_size():
    with pytest.raises(ValueError, match="'weight_kg'"):
        per_label("weight_kg")
