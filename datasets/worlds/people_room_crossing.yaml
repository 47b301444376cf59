# People in the paper's 15 x 10 m room (issue 15): one crossing the robot's way, one walking
# diagonally across it and one coming towards the robot, 0.3-1.1 m/s, among a table, chairs and
# boxes. Written for this project (no third-party data). Scenario format:
# lib/include/fusion/experiments/scenario.hpp.
scenario: people_room_crossing
description: "room 15 x 10 m, A -> B 10 m: three people crossing, diagonal and head-on (0.3-1.1 m/s), table, chairs, boxes"
timeout_s: 90
robot: {radius: 0.25, height: 1.0}
static_map: walls
world:
  rig: paper_robot
  start: [2.5, 5.0, 0]
  goal: [12.5, 5.0, 0]
  walls:
    - {from: [0, -0.05], to: [15, -0.05], thickness: 0.1, height: 2.8, name: wall_south}
    - {from: [0, 10.05], to: [15, 10.05], thickness: 0.1, height: 2.8, name: wall_north}
    - {from: [-0.05, 0], to: [-0.05, 10], thickness: 0.1, height: 2.8, name: wall_west}
    - {from: [15.05, 0], to: [15.05, 10], thickness: 0.1, height: 2.8, name: wall_east}
random:
  boxes:
    - {center: [5.0, 3.0], jitter: [0.5, 0.3, 30], size: [0.5, 0.5], z: [0, 0.6], name: box_1}
    - {center: [10.5, 7.2], jitter: [0.5, 0.3, 30], size: [0.6, 0.4], z: [0, 0.8], name: box_2}
  tables:
    - {pose: [7.5, 7.3, 0], jitter: [0.4, 0.2, 10], length: 1.6, width: 0.8, height: 0.75, name: table}
  chairs:
    - {pose: [7.5, 6.5, 90], jitter: [0.3, 0.1, 20], name: chair_1}
    - {pose: [9.0, 2.6, 180], jitter: [0.3, 0.3, 25], name: chair_2}
  people:
    - {waypoints: [[6.5, 9.5], [6.5, 0.5]], jitter: [0.6, 0.0], speed: [0.3, 1.1], start_time: [2, 9], mode: once, name: person_crossing}
    - {waypoints: [[13.5, 1.0], [3.0, 9.0]], jitter: [0.5, 0.5], speed: [0.3, 1.1], start_time: [0, 10], mode: once, name: person_diagonal}
    - {waypoints: [[14.5, 5.2], [0.5, 5.2]], jitter: [0.0, 0.5], speed: [0.3, 1.1], start_time: [8, 16], mode: once, name: person_head_on}
