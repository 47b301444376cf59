# A furnished office room, 8 m x 6 m, for the sim module (docs/world-format.md).
# Written for this project (no third-party data). Units: metres, degrees (yaw_deg and the
# third number of start / goal / pose), seconds, metres per second.
ceiling: 2.8
start: [1.0, 1.0, 30]
goal: [7.0, 5.0, 0]
rig: paper_robot

walls:
  - {from: [0, 0], to: [8, 0], thickness: 0.1, height: 2.8, name: wall_south}
  - {from: [8, 0], to: [8, 6], thickness: 0.1, height: 2.8, name: wall_east}
  - {from: [8, 6], to: [0, 6], thickness: 0.1, height: 2.8, name: wall_north}
  - {from: [0, 6], to: [0, 0], thickness: 0.1, height: 2.8, name: wall_west}

tables:
  - {pose: [3.5, 2.0, 0], length: 1.6, width: 0.8, height: 0.75, name: desk_a}
  - {pose: [5.5, 4.2, 90], length: 1.2, width: 0.8, height: 0.75, name: desk_b}

chairs:
  - {pose: [3.0, 1.3, 90], name: chair_a1}
  - {pose: [4.0, 1.3, 90], name: chair_a2}
  - {pose: [3.5, 2.75, -90], name: chair_a3}
  - {pose: [4.8, 4.2, 0], name: chair_b1}
  - {pose: [6.2, 4.2, 180], name: chair_b2}
  - {pose: [2.0, 4.5, 20], seat_height: 0.48, backrest_height: 1.0, name: armless_chair}

boxes:
  - {center: [7.6, 1.0], size: [0.6, 1.2], z: [0, 1.9], name: cabinet}
  - {center: [1.5, 5.7], size: [1.0, 0.4], yaw_deg: 0, z: [0, 0.9], name: shelf}
  - {center: [6.5, 1.8], size: [0.5, 0.5], yaw_deg: 30, z: [0, 0.6], name: crate}

cylinders:
  - {center: [5.0, 2.5], radius: 0.15, z: [0, 2.8], name: pillar}
  - {center: [0.5, 3.0], radius: 0.2, z: [0, 0.7], name: bin}

polygons:
  - {points: [[6.6, 5.9], [7.9, 5.9], [7.9, 4.3], [7.5, 4.3], [7.5, 5.5], [6.6, 5.5]], z: [0, 0.9], name: counter}

people:
  - {waypoints: [[1.0, 3.3], [6.5, 3.3]], speed: 1.0, mode: pingpong, name: walker}
  - {waypoints: [[2.3, 0.8], [2.3, 5.0], [1.2, 5.0]], speed: 0.7, mode: loop, radius: 0.22, height: 1.65, start_time: 2.0, name: visitor}
