# The paper's room experiment, A -> B 10 m (see paper_room_5m.yaml): two rows of shelves with a
# table in their middle cross the room (openings at the north wall, then at the south wall), a
# bench stands between them, a person walks across. Written for this project (no third-party
# data). Scenario format: lib/include/fusion/sim/scenario.hpp.
scenario: paper_room_10m
description: "room 15 x 10 m, A -> B 10 m: two rows of shelves with a table each, bench, boxes, chairs, person crossing"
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
  boxes:
    - {center: [4.8, 2.1], size: [0.5, 4.2], z: [0, 1.6], name: shelves_1_south}
    - {center: [4.8, 7.15], size: [0.5, 2.7], z: [0, 1.6], name: shelves_1_north}
    - {center: [10.4, 2.85], size: [0.5, 2.7], z: [0, 1.6], name: shelves_2_south}
    - {center: [10.4, 7.9], size: [0.5, 4.2], z: [0, 1.6], name: shelves_2_north}
random:
  boxes:
    - {center: [3.4, 3.2], jitter: [0.4, 0.3, 30], size: [0.5, 0.5], z: [0, 0.5], name: box_1}
    - {center: [8.0, 7.4], jitter: [0.4, 0.3, 30], size: [0.6, 0.4], z: [0, 0.7], name: box_2}
    - {center: [12.0, 2.2], jitter: [0.3, 0.3, 30], size: [0.6, 0.5], z: [0, 0.9], name: box_3}
  tables:
    - {pose: [4.8, 5.0, 90], jitter: [0.05, 0.05, 3], length: 1.6, width: 0.8, height: 0.75, name: table_1}
    - {pose: [10.4, 5.0, 90], jitter: [0.05, 0.05, 3], length: 1.6, width: 0.8, height: 0.72, name: table_2}
  chairs:
    - {pose: [7.5, 5.0, 0], jitter: [0.3, 0.3, 10], seat_width: 1.3, seat_depth: 0.45, name: bench}
    - {pose: [3.9, 6.3, 180], jitter: [0.15, 0.15, 25], name: chair_1}
    - {pose: [11.3, 3.8, 0], jitter: [0.15, 0.15, 25], name: chair_2}
  people:
    - {waypoints: [[8.9, 9.5], [8.9, 0.5]], jitter: [0.3, 0.3], speed: [0.8, 1.2], start_time: [8, 22], mode: once, name: person}
