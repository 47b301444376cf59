# People walking towards the robot along the paper's 50 x 4 m corridor (issue 15): one on the
# robot's line, one later slightly off it, 0.3-1.1 m/s, with a table and a bench along the walls.
# Written for this project (no third-party data). Scenario format:
# lib/include/fusion/experiments/scenario.hpp.
scenario: people_corridor_head_on
description: "corridor 50 x 4 m, A -> B 13 m: two people coming head-on (0.3-1.1 m/s), table, bench"
timeout_s: 90
robot: {radius: 0.25, height: 1.0}
static_map: walls
world:
  rig: paper_robot
  start: [3.0, 0.0, 0]
  goal: [16.0, 0.0, 0]
  walls:
    - {from: [0, -2.05], to: [50, -2.05], thickness: 0.1, height: 2.5, name: wall_south}
    - {from: [0, 2.05], to: [50, 2.05], thickness: 0.1, height: 2.5, name: wall_north}
    - {from: [-0.05, -2.1], to: [-0.05, 2.1], thickness: 0.1, height: 2.5, name: wall_west}
    - {from: [50.05, -2.1], to: [50.05, 2.1], thickness: 0.1, height: 2.5, name: wall_east}
random:
  tables:
    - {pose: [9.0, -1.55, 0], jitter: [0.5, 0.05, 5], length: 1.2, width: 0.7, height: 0.75, name: table}
  chairs:
    - {pose: [13.0, 1.6, 180], jitter: [0.4, 0.05, 10], seat_width: 1.2, seat_depth: 0.45, name: bench}
  people:
    - {waypoints: [[19.0, 0.0], [1.0, 0.0]], jitter: [0.5, 0.4], speed: [0.3, 1.1], start_time: [0, 4], mode: once, name: person_1}
    - {waypoints: [[24.0, 0.6], [1.0, 0.6]], jitter: [0.5, 0.4], speed: [0.3, 1.1], start_time: [6, 14], mode: once, name: person_2}
