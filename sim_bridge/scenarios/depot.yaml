# A real map nobody on the team drew: the Nav2 depot (30 m x 15 m, 0.05 m cells).
# "team:" means the team folder ($WAGGLE_TEAM_SHARED, else <repo>/../shared).
name: depot
seed: 11
map: team:maps/depot.yaml
wall_height_m: 2.0
stations:
  dock: [4.0, 7.5, 0]
  shelves: [20.0, 5.5, -90]
robots:
  - name: package
    kind: package
    pose: dock
  - name: messenger
    kind: messenger
    pose: [6.5, 7.5, 180]
humans:
  - name: carol
    pose: [8.5, 6.0, 150]
    body: neutral
    script:
      - {t: 3.0, body: follow_me}
      - {t: 7.0, body: neutral}
packages:
  - {name: p1, x: 21.0, y: 4.5, size: 0.3}
