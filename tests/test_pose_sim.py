"""The pose vocabulary read from the simulator's own humans (sim_bridge), with the simulator's landmark noise.

The simulator builds its humans and their landmarks itself (``sim_bridge.humans``
and ``sim_bridge.render``); the scenario scripts name poses with the
vocabulary's names. This test catches any drift between the two: every named
pose rendered by the simulator, with its default noise (pixel noise, z noise,
landmark dropouts), must give its command through the pose service's reader,
and no other command, ever.
"""

from __future__ import annotations

import collections
import math

import numpy as np
import pytest

from services.pose.reader import CommandReader
from services.pose.vocabulary import all_poses
from shared.camera import intrinsics_from_fov
from shared.messages import PoseLandmarks
from sim_bridge import humans, render

CAMERA = intrinsics_from_fov(640, 480, hfov_deg=69.0, mount_height_m=1.0, tilt_down_rad=0.05)
TRIALS = 6
FPS = 30.0


@pytest.mark.parametrize("name", sorted(all_poses()))
def test_simulated_human_pose_gives_its_command(name):
    want = all_poses()[name]
    rng = np.random.default_rng(sum(map(ord, name)))
    noise = render.LandmarkNoise()
    got = collections.Counter()
    for _ in range(TRIALS):
        distance = rng.uniform(2.5, 5.0)
        heading = math.pi + rng.uniform(-0.6, 0.6)  # roughly facing the robot at the origin
        pts3 = humans.human_landmarks_3d(name, x=distance, y=rng.uniform(-0.5, 0.5), heading=heading)
        reader = CommandReader()
        first = None
        for i in range(int(2.0 * FPS)):
            lm = render.project_landmarks(pts3, (0.0, 0.0, 0.0), CAMERA, None, noise, rng)
            assert lm is not None and lm.shape == (33, 4)
            _, cmd = reader.update(PoseLandmarks(human="h", points=lm.tolist(), stamp=i / FPS), CAMERA, (0.0, 0.0, 0.0))
            if cmd is not None:
                assert (cmd.command, cmd.package) == (want.command, want.package), f"{name} gave {cmd.command}"
                first = first or cmd
        got[first is not None] += 1
    if want.command == "none":
        assert got[True] == 0
    else:
        assert got[True] >= TRIALS - 1, f"{name}: command in only {got[True]}/{TRIALS} trials of 2 s"
