# The paper's corridor experiment (Canh et al., "Multisensor Data Fusion for Reliable Obstacle
# Avoidance"): a 50 m x 4 m corridor, the robot drives from A to B 10 m ahead past boxes, chairs,
# a table and a person who walks across its way. Written for this project (no third-party data).
# Scenario format: lib/include/fusion/sim/scenario.hpp; world format: docs/world-format.md.
# The table and the bench stand across the path with their legs wide apart: the LiDAR (0.30 m)
# sees only legs with room between them; the top (0.71 m) and the seat (0.41 m) are below the
# robot's 1.0 m height. Placement and the person's timing vary with the seed.
scenario: paper_corridor_10m
description: "corridor 50 x 4 m, A -> B 10 m: box, table across the path, person crossing, bench across the path"
timeout_s: 60
robot: {radius: 0.25, height: 1.0}
static_map: walls
world:
  rig: paper_robot
  start: [3.0, 0.0, 0]
  goal: [13.0, 0.0, 0]
  walls:
    - {from: [0, -2.05], to: [50, -2.05], thickness: 0.1, height: 2.5, name: wall_south}
    - {from: [0, 2.05], to: [50, 2.05], thickness: 0.1, height: 2.5, name: wall_north}
    - {from: [-0.05, -2.1], to: [-0.05, 2.1], thickness: 0.1, height: 2.5, name: wall_west}
    - {from: [50.05, -2.1], to: [50.05, 2.1], thickness: 0.1, height: 2.5, name: wall_east}
random:
  boxes:
    - {center: [5.0, 1.45], jitter: [0.4, 0.2, 20], size: [0.5, 0.5], z: [0, 0.5], name: box_1}
    - {center: [11.2, -1.5], jitter: [0.4, 0.15, 20], size: [0.6, 0.4], z: [0, 0.8], name: box_2}
  tables:
    # length along the corridor's width: legs 1.0 m apart across the path
    - {pose: [6.8, 0.0, 90], jitter: [0.3, 0.25, 8], length: 1.2, width: 0.8, height: 0.75, name: table}
  chairs:
    # chair_1/chair_2 stand against the walls beside the table: 0.78 m between seat and table
    # edge on either side at the nominal pose (at y = +-1.45, as first written, it was 0.63 m, the
    # limit of a 0.5 m robot with 5 cm margins, and the 5 cm cells decided whether a path existed)
    # a waiting-room bench (a chair 1.3 m wide): legs only at its ends, across the path
    - {pose: [10.2, 0.0, 0], jitter: [0.3, 0.25, 8], seat_width: 1.3, seat_depth: 0.45, name: bench}
    - {pose: [6.8, -1.6, 90], jitter: [0.15, 0.05, 20], name: chair_1}
    - {pose: [6.8, 1.6, -90], jitter: [0.15, 0.05, 20], name: chair_2}
  people:
    # walks across the corridor in front of the robot, once; when depends on the seed
    - {waypoints: [[8.6, -1.8], [8.6, 1.8]], jitter: [0.4, 0.0], speed: [0.8, 1.2], start_time: [6, 16], mode: once, name: person}
