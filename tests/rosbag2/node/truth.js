// The ROS 2 messages of the interop bags, by formula. write_bags.js writes them; check_export.js
// compares what fusion-export wrote (after fusion-import read these bags) with them;
// tests/rosbag2/test_rosbag2_tools.cpp recomputes the same formulas (NodeTruth): keep all in step.
"use strict";

const T0_NS = 100n * 1000000000n;
const FRAMES = 5;
const FRAME_DT_NS = 50000000n;
const W = 8, H = 6;

function stamp(ns) {
  return { sec: Number(ns / 1000000000n), nanosec: Number(ns % 1000000000n) };
}
function frameTime(k) { return T0_NS + BigInt(k) * FRAME_DT_NS; }

// Depth in millimetres (16UC1), 0 = no measurement.
function depthValue(k, p) { return p % 5 === 2 ? 0 : (300 + 100 * k + 7 * p) % 65536; }
function depthImage(k) {
  const data = new Uint8Array(W * H * 2);
  const view = new DataView(data.buffer);
  for (let p = 0; p < W * H; ++p) view.setUint16(2 * p, depthValue(k, p), true);
  return {
    header: { stamp: stamp(frameTime(k)), frame_id: "camera_depth_optical_frame" },
    height: H, width: W, encoding: "16UC1", is_bigendian: 0, step: W * 2, data,
  };
}
const K = [5, 0, 3.5, 0, 5.5, 2.5, 0, 0, 1];
const D = [0.1, -0.05, 0.001, -0.002, 0.01];
function cameraInfo(k) {
  return {
    header: { stamp: stamp(frameTime(k)), frame_id: "camera_depth_optical_frame" },
    height: H, width: W, distortion_model: "plumb_bob", d: D, k: K,
    r: [1, 0, 0, 0, 1, 0, 0, 0, 1], p: [5, 0, 3.5, 0, 0, 5.5, 2.5, 0, 0, 0, 1, 0],
    binning_x: 0, binning_y: 0, roi: { x_offset: 0, y_offset: 0, height: 0, width: 0, do_rectify: false },
  };
}
const BEAMS = 9;
function scanTime(k) { return frameTime(k) + 10000000n; }
function scanRange(k, i) { return i === 4 ? Infinity : Math.fround(1 + 0.1 * i + 0.01 * k); }
function scan(k) {
  const ranges = new Float32Array(BEAMS);
  for (let i = 0; i < BEAMS; ++i) ranges[i] = scanRange(k, i);
  return {
    header: { stamp: stamp(scanTime(k)), frame_id: "laser" },
    angle_min: -1.0, angle_max: -1.0 + 0.25 * (BEAMS - 1), angle_increment: 0.25, time_increment: 0, scan_time: 0.1,
    range_min: 0.05, range_max: 10.0, ranges, intensities: new Float32Array(0),
  };
}
function odomTime(k) { return frameTime(k) + 20000000n; }
function odomPose(k) { return { x: 0.1 * k, y: -0.05 * k, yaw: 0.1 * k, v: 0.2, omega: 0.1 }; }
function yawQuat(yaw) { return { x: 0, y: 0, z: Math.sin(yaw / 2), w: Math.cos(yaw / 2) }; }
function odometry(k) {
  const o = odomPose(k);
  const cov = new Float64Array(36);
  return {
    header: { stamp: stamp(odomTime(k)), frame_id: "odom" }, child_frame_id: "base_link",
    pose: { pose: { position: { x: o.x, y: o.y, z: 0 }, orientation: yawQuat(o.yaw) }, covariance: cov },
    twist: { twist: { linear: { x: o.v, y: 0, z: 0 }, angular: { x: 0, y: 0, z: o.omega } }, covariance: cov },
  };
}
function cmdTime(k) { return frameTime(k) + 30000000n; }
function cmdVel(k) { return { v: 0.3 + 0.01 * k, omega: -0.2 + 0.02 * k }; }
function twist(k) {
  const c = cmdVel(k);
  return { linear: { x: c.v, y: 0, z: 0 }, angular: { x: 0, y: 0, z: c.omega } };
}
// base_link -> laser, base_link -> camera_depth_optical_frame (the usual optical rotation).
const STATIC = [
  { parent: "base_link", child: "laser", t: [0.1, 0, 0.3], q: { x: 0, y: 0, z: 0, w: 1 } },
  { parent: "base_link", child: "camera_depth_optical_frame", t: [0.2, 0.05, 0.4], q: { x: -0.5, y: 0.5, z: -0.5, w: 0.5 } },
];
function tfStatic() {
  return {
    transforms: STATIC.map((s) => ({
      header: { stamp: stamp(T0_NS), frame_id: s.parent }, child_frame_id: s.child,
      transform: { translation: { x: s.t[0], y: s.t[1], z: s.t[2] }, rotation: s.q },
    })),
  };
}
const MAP_W = 4, MAP_H = 3;
function mapCell(i) { return i % 3 === 0 ? 100 : i % 3 === 1 ? 0 : -1; }
function map() {
  const data = new Int8Array(MAP_W * MAP_H);
  for (let i = 0; i < data.length; ++i) data[i] = mapCell(i);
  return {
    header: { stamp: stamp(T0_NS), frame_id: "map" },
    info: {
      map_load_time: stamp(T0_NS), resolution: 0.5, width: MAP_W, height: MAP_H,
      origin: { position: { x: -1, y: -0.5, z: 0 }, orientation: { x: 0, y: 0, z: 0, w: 1 } },
    },
    data,
  };
}

// ROS 2 .msg definitions in rosbag2's ros2msg layout, written here independently of the C++ ones
// (with comments, as rosbag2 stores them).
const SEP = "=".repeat(80);
const MSGS = {
  "builtin_interfaces/msg/Time": "# seconds\nint32 sec\n# nanoseconds\nuint32 nanosec\n",
  "std_msgs/msg/Header": "# Standard metadata\nbuiltin_interfaces/Time stamp\nstring frame_id\n",
  "sensor_msgs/msg/Image":
    "std_msgs/Header header # Header timestamp\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\nuint32 step\nuint8[] data\n",
  "sensor_msgs/msg/RegionOfInterest": "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n",
  "sensor_msgs/msg/CameraInfo":
    "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\nfloat64[] d\nfloat64[9]  k\nfloat64[9]  r\nfloat64[12] p\nuint32 binning_x\nuint32 binning_y\nRegionOfInterest roi\n",
  "sensor_msgs/msg/LaserScan":
    "std_msgs/Header header\nfloat32 angle_min\nfloat32 angle_max\nfloat32 angle_increment\nfloat32 time_increment\nfloat32 scan_time\nfloat32 range_min\nfloat32 range_max\nfloat32[] ranges\nfloat32[] intensities\n",
  "geometry_msgs/msg/Point": "float64 x\nfloat64 y\nfloat64 z\n",
  "geometry_msgs/msg/Vector3": "float64 x\nfloat64 y\nfloat64 z\n",
  "geometry_msgs/msg/Quaternion": "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
  "geometry_msgs/msg/Pose": "Point position\nQuaternion orientation\n",
  "geometry_msgs/msg/PoseWithCovariance": "Pose pose\nfloat64[36] covariance\n",
  "geometry_msgs/msg/Twist": "Vector3  linear\nVector3  angular\n",
  "geometry_msgs/msg/TwistWithCovariance": "Twist twist\nfloat64[36] covariance\n",
  "geometry_msgs/msg/Transform": "Vector3 translation\nQuaternion rotation\n",
  "geometry_msgs/msg/TransformStamped": "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
  "geometry_msgs/msg/PoseStamped": "std_msgs/Header header\nPose pose\n",
  "nav_msgs/msg/Odometry":
    "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n",
  "nav_msgs/msg/MapMetaData":
    "builtin_interfaces/Time map_load_time\nfloat32 resolution\nuint32 width\nuint32 height\ngeometry_msgs/Pose origin\n",
  "nav_msgs/msg/OccupancyGrid": "std_msgs/Header header\nMapMetaData info\nint8[] data\n",
  "tf2_msgs/msg/TFMessage": "geometry_msgs/TransformStamped[] transforms\n",
};
function deps(type, seen = new Set([type]), order = []) {
  const pkg = type.split("/")[0];
  for (const line of MSGS[type].split("\n")) {
    const t = line.replace(/#.*/, "").trim().split(/\s+/)[0];
    if (!t) continue;
    const base = t.replace(/\[.*\]/, "");
    if (/^(bool|byte|char|u?int(8|16|32|64)|float(32|64)|w?string)$/.test(base)) continue;
    const full = base.includes("/") ? base.replace("/", "/msg/") : `${pkg}/msg/${base}`;
    if (!seen.has(full)) {
      seen.add(full);
      order.push(full);
      deps(full, seen, order);
    }
  }
  return order;
}
function definition(type) {
  // "MSG: pkg/Type": the form @foxglove/rosmsg (Foxglove's parser) resolves.
  return MSGS[type] + deps(type).map((d) => `${SEP}\nMSG: ${d.replace("/msg/", "/")}\n${MSGS[d]}`).join("");
}

// Every message of a bag, in time order: [topic, type, log time (ns, bigint), message].
function messages() {
  const out = [];
  out.push(["/tf_static", "tf2_msgs/msg/TFMessage", T0_NS, tfStatic()]);
  out.push(["/map", "nav_msgs/msg/OccupancyGrid", T0_NS, map()]);
  for (let k = 0; k < FRAMES; ++k) {
    out.push(["/camera/depth/image_rect_raw", "sensor_msgs/msg/Image", frameTime(k), depthImage(k)]);
    out.push(["/camera/depth/camera_info", "sensor_msgs/msg/CameraInfo", frameTime(k), cameraInfo(k)]);
    out.push(["/scan", "sensor_msgs/msg/LaserScan", scanTime(k), scan(k)]);
    out.push(["/odom", "nav_msgs/msg/Odometry", odomTime(k), odometry(k)]);
    out.push(["/cmd_vel", "geometry_msgs/msg/Twist", cmdTime(k), twist(k)]);
  }
  return out;
}

module.exports = {
  T0_NS, FRAMES, W, H, BEAMS, K, D, STATIC, MAP_W, MAP_H,
  frameTime, scanTime, odomTime, cmdTime, depthValue, scanRange, odomPose, cmdVel, mapCell,
  definition, messages,
};
