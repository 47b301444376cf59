# A differential-drive robot as docs/your-robot.md builds it: two D435i (colour + depth), each
# tilted 15 deg up and yawed 30 deg outwards, a Hokuyo between them, REP-105 frames.
base_frame: base_footprint        # the floor frame (the project's base_link); base_link is the body
sensors:
  cam_left_color:                 # the colour camera: the one fusion-calibrate calibrates
    type: camera
    intrinsics: [910.0, 910.0, 640.0, 360.0]
    distortion_model: radtan
    distortion_coeffs: [0.0, 0.0, 0.0, 0.0]
    resolution: [1280, 720]
  cam_left:                       # the depth camera: the one fusion-project projects
    type: depth
    intrinsics: [426.0, 426.0, 424.0, 240.0]
    resolution: [848, 480]
    depth_scale: 0.001
    range_max: 6.0
  cam_right_color:
    type: camera
    intrinsics: [910.0, 910.0, 640.0, 360.0]
    distortion_model: radtan
    distortion_coeffs: [0.0, 0.0, 0.0, 0.0]
    resolution: [1280, 720]
  cam_right:
    type: depth
    intrinsics: [426.0, 426.0, 424.0, 240.0]
    resolution: [848, 480]
    depth_scale: 0.001
    range_max: 6.0
  laser: {type: scan, angle_min: -2.0944, angle_max: 2.0944, range_max: 5.6}
  pose: {type: pose}
  odom: {type: odometry}
transforms:
  - {parent: base_footprint, child: base_link, xyz: [0.0, 0.0, 0.08], rpy: [0, 0, 0]}
  - {parent: base_link, child: laser, xyz: [0.12, 0.0, 0.22], rpy: [0, 0, 0]}
  # fusion-rig optical-rpy --tilt-up-deg 15 --yaw-left-deg 30   (and -30 for the right camera)
  - {parent: base_link, child: cam_left_color, xyz: [0.12, 0.10, 0.12], rpy: [-1.308997, 0.0, -1.047198]}
  - {parent: base_link, child: cam_right_color, xyz: [0.12, -0.10, 0.12], rpy: [-1.308997, 0.0, -2.094395]}
  # T_color_depth, the factory extrinsic of each D435i (depth origin 15 mm left of the colour's)
  - {parent: cam_left_color, child: cam_left, xyz: [-0.015, 0.0, 0.0], rpy: [0, 0, 0]}
  - {parent: cam_right_color, child: cam_right, xyz: [-0.015, 0.0, 0.0], rpy: [0, 0, 0]}
