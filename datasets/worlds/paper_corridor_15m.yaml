# The paper's corridor experiment, A -> B 15 m (see paper_corridor_10m.yaml). Written for this
# project (no third-party data). Scenario format: lib/include/fusion/sim/scenario.hpp.
scenario: paper_corridor_15m
description: "corridor 50 x 4 m, A -> B 15 m: boxes, two tables and a bench across the path, chairs, person crossing"
timeout_s: 80
robot: {radius: 0.25, height: 1.0}
static_map: walls
world:
  rig: paper_robot
  start: [3.0, 0.0, 0]
  goal: [18.0, 0.0, 0]
  walls:
    - {from: [0, -2.05], to: [50, -2.05], thickness: 0.1, height: 2.5, name: wall_south}
    - {from: [0, 2.05], to: [50, 2.05], thickness: 0.1, height: 2.5, name: wall_north}
    - {from: [-0.05, -2.1], to: [-0.05, 2.1], thickness: 0.1, height: 2.5, name: wall_west}
    - {from: [50.05, -2.1], to: [50.05, 2.1], thickness: 0.1, height: 2.5, name: wall_east}
random:
  boxes:
    - {center: [5.0, -1.45], jitter: [0.4, 0.2, 20], size: [0.5, 0.5], z: [0, 0.5], name: box_1}
    - {center: [11.5, 1.5], jitter: [0.4, 0.15, 20], size: [0.6, 0.4], z: [0, 0.8], name: box_2}
    - {center: [16.0, -1.5], jitter: [0.4, 0.15, 20], size: [0.5, 0.5], z: [0, 0.6], name: box_3}
  tables:
    - {pose: [7.0, 0.0, 90], jitter: [0.3, 0.25, 8], length: 1.2, width: 0.8, height: 0.75, name: table_1}
    - {pose: [14.5, 0.0, 90], jitter: [0.3, 0.3, 8], length: 1.4, width: 0.7, height: 0.72, name: table_2}
  chairs:
    # chair_1/chair_2 stand against the walls beside the table: 0.78 m between seat and table
    # edge on either side at the nominal pose (at y = +-1.45, as first written, it was 0.63 m, the
    # limit of a 0.5 m robot with 5 cm margins, and the 5 cm cells decided whether a path existed)
    - {pose: [10.0, 0.0, 0], jitter: [0.3, 0.25, 8], seat_width: 1.3, seat_depth: 0.45, name: bench}
    - {pose: [7.0, -1.6, 90], jitter: [0.15, 0.05, 20], name: chair_1}
    - {pose: [7.0, 1.6, -90], jitter: [0.15, 0.05, 20], name: chair_2}
    - {pose: [14.5, 1.5, -90], jitter: [0.15, 0.1, 20], name: chair_3}
  people:
    - {waypoints: [[12.2, 1.8], [12.2, -1.8]], jitter: [0.4, 0.0], speed: [0.8, 1.2], start_time: [12, 24], mode: once, name: person}
