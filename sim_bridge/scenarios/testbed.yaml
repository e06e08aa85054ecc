# The paper's industrial testbed (15 m x 6 m hall: conveyor belt, pick-to-light rack,
# fixed manipulator cell). Format: see sim_bridge/scenario.py. Angles in degrees.
name: testbed
seed: 7
map: builtin:testbed
robots:
  - name: package
    kind: package
    pose: [3.0, 3.0, 0]          # x [m], y [m], yaw [deg]
  - name: messenger
    kind: messenger
    pose: [5.5, 3.0, 180]        # facing the package robot, 2.5 m ahead of it
humans:
  - name: alice
    pose: [2.6, 2.2, 15]         # x, y, heading [deg]: faces the messenger, 3 m away, in its camera's view
    body: neutral
    shirt: [200, 60, 40]
    script:
      - {t: 4.0, body: package_2}
      - {t: 8.0, body: neutral}
      - {t: 12.0, body: point_left}
      - {t: 16.0, body: neutral}
  - name: bob
    pose: [11.0, 4.5, -90]
    body: neutral
    shirt: [40, 120, 60]
    script:
      - {t: 5.0, x: 11.0, y: 1.5}   # walks 3 m south, arriving at t = 5 s
      - {t: 6.0, heading: 90}
      - {t: 11.0, x: 11.0, y: 4.5}
packages:
  - {name: p1, x: 14.47, y: 2.2, z: 0.60, size: 0.25}
  - {name: p2, x: 14.47, y: 3.0, z: 1.10, size: 0.25}
  - {name: p3, x: 14.47, y: 3.8, z: 0.60, size: 0.25}
