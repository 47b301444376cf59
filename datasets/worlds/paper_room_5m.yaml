# The paper's room experiment (Canh et al.): a 15 m x 10 m room, the robot drives from A to B
# 5 m away. A row of shelves with a table in its middle divides the room (the way round is the
# opening at the north wall); a bench stands beyond it and a person walks across the robot's way.
# The table's legs are 1.4 m apart across the path: the LiDAR (0.30 m) sees room between them,
# the top (0.71 m) is below the robot's 1.0 m height. Written for this project (no third-party
# data). Scenario format: lib/include/fusion/sim/scenario.hpp.
scenario: paper_room_5m
description: "room 15 x 10 m, A -> B 5 m: shelves and a table across the room (opening at the north wall), bench, boxes, person crossing"
timeout_s: 60
robot: {radius: 0.25, height: 1.0}
static_map: walls
world:
  rig: paper_robot
  start: [5.0, 5.0, 0]
  goal: [10.0, 5.0, 0]
  walls:
    - {from: [0, -0.05], to: [15, -0.05], thickness: 0.1, height: 2.8, name: wall_south}
    - {from: [0, 10.05], to: [15, 10.05], thickness: 0.1, height: 2.8, name: wall_north}
    - {from: [-0.05, 0], to: [-0.05, 10], thickness: 0.1, height: 2.8, name: wall_west}
    - {from: [15.05, 0], to: [15.05, 10], thickness: 0.1, height: 2.8, name: wall_east}
  boxes:
    - {center: [6.8, 2.1], size: [0.5, 4.2], z: [0, 1.6], name: shelves_south}
    - {center: [6.8, 7.15], size: [0.5, 2.7], z: [0, 1.6], name: shelves_north}
random:
  boxes:
    - {center: [5.6, 3.3], jitter: [0.3, 0.3, 30], size: [0.5, 0.5], z: [0, 0.5], name: box_1}
    - {center: [9.0, 7.2], jitter: [0.3, 0.3, 30], size: [0.6, 0.4], z: [0, 0.7], name: box_2}
  tables:
    - {pose: [6.8, 5.0, 90], jitter: [0.05, 0.05, 3], length: 1.6, width: 0.8, height: 0.75, name: table}
  chairs:
    - {pose: [8.9, 5.0, 0], jitter: [0.2, 0.3, 10], seat_width: 1.3, seat_depth: 0.45, name: bench}
    - {pose: [5.9, 6.4, 180], jitter: [0.15, 0.15, 25], name: chair_1}
  people:
    - {waypoints: [[7.9, 9.5], [7.9, 1.0]], jitter: [0.3, 0.3], speed: [0.8, 1.2], start_time: [2, 12], mode: once, name: person}
