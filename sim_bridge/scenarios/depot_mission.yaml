# The demo mission on a real map: the Nav2 depot (team folder, maps/depot.yaml), in its open west hall.
# Same geometry as mission.yaml, moved to where the depot has room:  waggle demo --scenario depot_mission
name: depot_mission
seed: 11
map: team:maps/depot.yaml
wall_height_m: 2.0
stations:
  dock: [4.0, 7.5, 0]
  bay: [9.0, 8.9, 0]           # 5.2 m from the package robot, where Alice points
  shelves: [20.0, 2.6, -90]
robots:
  - name: package
    kind: package
    pose: [4.0, 7.5, 0]          # x [m], y [m], yaw [deg]: sees the messenger and the human
    # 15 Hz, as in the full evaluation (waggle eval); 30 Hz leaves a 2-core machine short of the 1.5x sim rate
    camera: {rate_hz: 15}
  - name: messenger
    kind: messenger
    pose: [7.25, 7.58, -1.8]     # faces the human, 2.5 m away
humans:
  - name: alice
    pose: [9.75, 7.5, 178.2]     # faces the messenger
    body: neutral
    shirt: [200, 60, 40]
mission:
  human: alice
  point_body: point_right
  destination: bay
  walk_to: [12.0, 7.9]
