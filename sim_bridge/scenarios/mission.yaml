# The demo mission in the paper's testbed (waggle demo's default).
# Format: see sim_bridge/scenario.py; the `mission:` section is read by waggle demo only.
#
# Alice faces the messenger; her right arm points 60 deg to the right of where she faces,
# at the `conveyor` station, 5.2 m from the package robot, with no other station within
# 60 deg of her aim (the paper's code, r = k*T, cannot say less than about 4.9 m at the
# messenger's top speed).
name: mission
seed: 11
map: builtin:testbed
robots:
  - name: package
    kind: package
    pose: [2.5, 3.0, 0]          # x [m], y [m], yaw [deg]: sees the messenger and the human
    # 15 Hz, as in the full evaluation (waggle eval); 30 Hz leaves a 2-core machine short of the 1.5x sim rate
    camera: {rate_hz: 15}
  - name: messenger
    kind: messenger
    pose: [5.75, 3.08, -1.8]     # faces the human, 2.5 m away
humans:
  - name: alice
    pose: [8.25, 3.0, 178.2]     # faces the messenger
    body: neutral
    shirt: [200, 60, 40]
mission:
  human: alice
  point_body: point_right
  destination: conveyor        # (7.5, 4.4)
  walk_to: [10.5, 3.4]         # where she walks while the package robot follows her
