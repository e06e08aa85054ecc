"""Checks and benchmarks of the services that need the simulator (each ``python -m sim_bridge.checks.<name>``).

They live here, not beside the service they measure, because a package under ``services/`` never imports
``sim_bridge`` (tests/test_dependency_direction.py): a robot runs the services without the simulator.

* :mod:`~sim_bridge.checks.dance_sim_check` -- the messenger's triangles in the pymunk world: drawn
  direction and T against eq. 1.
* :mod:`~sim_bridge.checks.dance_ranging_bench` -- the messenger ranging the package robot from its
  detection boxes on rendered frames.
* :mod:`~sim_bridge.checks.decode_capture_sim` -- record GestureTraces from ``waggle eval`` cases
  (tests/data/traces/sim, ``waggle classify calibrate --traces``).
* :mod:`~sim_bridge.checks.track_depth_report` -- robust vs mean box depth on rendered frames.
* :mod:`~sim_bridge.checks.detect_bench` -- the builtin detector's speed on rendered frames
  (``waggle bench detect``).
"""
