"""The pymunk world that stands in for the physical one, bridged onto zenoh.

Modules
-------
* :mod:`sim_bridge.world` -- the in-process, deterministic :class:`~sim_bridge.world.World`
  (robots, humans, odometry error model, collisions, cameras on demand).
* :mod:`sim_bridge.scenario` -- scenario files (YAML) and their validation.
* :mod:`sim_bridge.static` -- the built-in testbed hall and occupancy-map geometry.
* :mod:`sim_bridge.render` -- the vectorised RGB-D renderer, ground-truth boxes, landmarks.
* :mod:`sim_bridge.humans` -- body poses, skeleton, the 33 BlazePose landmarks.
* :mod:`sim_bridge.models`, :mod:`sim_bridge.faces` -- what bodies look like, as planar faces.
* :mod:`sim_bridge.bridge` -- :class:`~sim_bridge.bridge.SimCore` (sensor schedule, no
  transport) and :class:`~sim_bridge.bridge.Bridge` (one zenoh domain per robot).
* :mod:`sim_bridge.cli` -- ``waggle sim SCENARIO``.
* :mod:`sim_bridge.topview` -- top-view PNG, MP4/GIF, camera frame dumps.
* :mod:`sim_bridge.dataset` -- random rendered frames for detector training.
* :mod:`sim_bridge.bench` -- the render/physics benchmark (``waggle bench render``).
* :mod:`sim_bridge.detector` -- ``waggle detector train|eval|export-dataset`` on rendered frames.
* :mod:`sim_bridge.export_map` -- the testbed as the map file the robots plan on (shared/maps_data).
* :mod:`sim_bridge.checks` -- checks and benchmarks of the services that need the simulator.

Quick start (in process, no network)::

    from sim_bridge.world import World
    world = World.from_scenario("sim_bridge/scenarios/testbed.yaml", seed=1)
    world.set_cmd_vel("messenger", 0.1, 0.2)
    world.step(0.1)
    frame = world.render_camera("package")          # rgb, depth_mm, ground-truth boxes
    landmarks = world.landmarks("package", frame)   # [(human, (33, 4) array)]
"""
