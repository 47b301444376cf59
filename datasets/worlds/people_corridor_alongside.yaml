# A person walking ahead of the robot in its direction along the paper's 50 x 4 m corridor, slower
# than the robot (0.3-0.5 m/s), and one coming the other way on the other side (issue 15): the
# robot follows or overtakes. Written for this project (no third-party data). Scenario format:
# lib/include/fusion/experiments/scenario.hpp.
scenario: people_corridor_alongside
description: "corridor 50 x 4 m, A -> B 13 m: a person walking ahead in the robot's direction (0.3-0.5 m/s), one coming the other way"
timeout_s: 100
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
  chairs:
    - {pose: [9.0, -1.65, 90], jitter: [0.5, 0.05, 15], name: chair}
  people:
    - {waypoints: [[5.0, 0.0], [30.0, 0.0]], jitter: [0.5, 0.5], speed: [0.3, 0.5], start_time: [0, 2], mode: once, name: person_ahead}
    - {waypoints: [[22.0, 1.1], [1.0, 1.1]], jitter: [1.0, 0.3], speed: [0.6, 1.1], start_time: [0, 8], mode: once, name: person_oncoming}
