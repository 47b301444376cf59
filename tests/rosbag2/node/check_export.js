// Reads an MCAP file that fusion-export wrote from a log that fusion-import made of the interop
// bag (write_bags.js), with independent readers: @mcap/core (container, CRCs checked),
// @foxglove/rosmsg + @foxglove/rosmsg2-serialization (CDR, from the file's own schemas) or
// JSON.parse (Foxglove's schemas, each message validated with ajv against the official JSON
// schema of @foxglove/schemas), and compares every message with truth.js.
// Prints "checked N messages" and one line per topic; exits 1 naming the first mismatch.
//
// usage: node check_export.js FILE ros2|foxglove
"use strict";

const fs = require("fs");
const { McapStreamReader } = require("@mcap/core");
const { parse } = require("@foxglove/rosmsg");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");
const zstd = require("@foxglove/wasm-zstd");
const lz4 = require("@foxglove/wasm-lz4");
const Ajv = require("ajv");
const foxgloveSchemas = require("@foxglove/schemas/jsonschema");
const truth = require("./truth");

const TOL = 1e-9;  // doubles through our text formats and quaternions
const [file, mode] = process.argv.slice(2);

function fail(msg) {
  console.error(`check_export: ${file}: ${msg}`);
  process.exit(1);
}
function near(a, b, what, tol = TOL) {
  if (!(Math.abs(a - b) <= tol)) fail(`${what}: ${a} != ${b}`);
}
function eq(a, b, what) {
  if (a !== b) fail(`${what}: ${JSON.stringify(a)} != ${JSON.stringify(b)}`);
}
function ns(t) {  // {sec, nanosec|nsec} -> BigInt ns
  return BigInt(t.sec) * 1000000000n + BigInt(t.nanosec !== undefined ? t.nanosec : t.nsec);
}
function yawOf(q) { return Math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z)); }
function bytesOf(data) {  // CDR: Uint8Array; JSON: base64 string
  return typeof data === "string" ? Buffer.from(data, "base64") : Buffer.from(data.buffer, data.byteOffset, data.byteLength);
}

const ajv = new Ajv({ strict: false, allErrors: true });
const validators = new Map();
function validateFoxglove(name, msg, topic) {
  if (!name.startsWith("foxglove.")) return;  // fusion.Twist: a plain object of our own
  const official = foxgloveSchemas[name.slice("foxglove.".length)];
  if (!official) fail(`${topic}: ${name} is not one of @foxglove/schemas' schemas`);
  if (!validators.has(name)) validators.set(name, ajv.compile(official));
  // The one documented deviation: a beam without a return is null (JSON has no infinity); the
  // schema wants a number there.
  const m = name === "foxglove.LaserScan" ? { ...msg, ranges: msg.ranges.map((r) => (r === null ? NaN : r)) } : msg;
  if (!validators.get(name)(m)) fail(`${topic}: not a valid ${name}: ${ajv.errorsText(validators.get(name).errors)}`);
}

async function main() {
  await zstd.isLoaded;
  await lz4.isLoaded;
  const reader = new McapStreamReader({
    validateCrcs: true,
    decompressHandlers: {
      zstd: (data, size) => zstd.decompress(data, Number(size)),
      lz4: (data, size) => lz4(data, Number(size)),
    },
  });
  reader.append(fs.readFileSync(file));
  const schemas = new Map(), channels = new Map(), decoders = new Map();
  const byTopic = new Map();
  for (let r; (r = reader.nextRecord()); ) {
    if (r.type === "Schema") schemas.set(r.id, r);
    if (r.type === "Channel") channels.set(r.id, r);
    if (r.type !== "Message") continue;
    const ch = channels.get(r.channelId);
    const schema = schemas.get(ch.schemaId);
    let msg;
    if (mode === "ros2") {
      eq(ch.messageEncoding, "cdr", `${ch.topic}: message encoding`);
      eq(schema.encoding, "ros2msg", `${ch.topic}: schema encoding`);
      if (!decoders.has(schema.id))
        decoders.set(schema.id, new MessageReader(parse(new TextDecoder().decode(schema.data), { ros2: true })));
      msg = decoders.get(schema.id).readMessage(r.data);
    } else {
      eq(ch.messageEncoding, "json", `${ch.topic}: message encoding`);
      eq(schema.encoding, "jsonschema", `${ch.topic}: schema encoding`);
      JSON.parse(new TextDecoder().decode(schema.data));  // the schema is JSON
      msg = JSON.parse(new TextDecoder().decode(r.data));
      validateFoxglove(schema.name, msg, ch.topic);
    }
    if (!byTopic.has(ch.topic)) byTopic.set(ch.topic, { schema: schema.name, messages: [] });
    byTopic.get(ch.topic).messages.push({ t: r.logTime, msg });
  }
  if (!reader.done()) fail("the file ends before its footer");
  const fox = mode === "foxglove";
  const topic = (name, schema, count) => {
    const t = byTopic.get(name);
    if (!t) fail(`no topic ${name} (topics: ${[...byTopic.keys()].join(", ")})`);
    eq(t.schema, schema, `${name}: schema name`);
    if (count !== undefined) eq(t.messages.length, count, `${name}: message count`);
    return t.messages;
  };
  const F = truth.FRAMES;

  topic("/camera/depth/image_rect_raw", fox ? "foxglove.RawImage" : "sensor_msgs/msg/Image", F).forEach(({ t, msg }, k) => {
    eq(t, truth.frameTime(k), `image ${k} log time`);
    eq(ns(fox ? msg.timestamp : msg.header.stamp), truth.frameTime(k), `image ${k} stamp`);
    eq(fox ? msg.frame_id : msg.header.frame_id, "camera_depth_optical_frame", `image ${k} frame`);
    eq(msg.encoding, "16UC1", `image ${k} encoding`);
    eq(msg.width, truth.W, `image ${k} width`);
    eq(msg.height, truth.H, `image ${k} height`);
    const b = bytesOf(msg.data);
    eq(b.length, truth.W * truth.H * 2, `image ${k} bytes`);
    for (let p = 0; p < truth.W * truth.H; ++p) eq(b.readUInt16LE(2 * p), truth.depthValue(k, p), `image ${k} pixel ${p}`);
  });
  topic("/camera/depth/camera_info", fox ? "foxglove.CameraCalibration" : "sensor_msgs/msg/CameraInfo", F).forEach(({ msg }, k) => {
    const Kx = fox ? msg.K : msg.k, Dx = fox ? msg.D : msg.d;
    truth.K.forEach((v, i) => near(Kx[i], v, `camera_info ${k} K[${i}]`));
    eq(Dx.length, truth.D.length, `camera_info ${k} D length`);
    truth.D.forEach((v, i) => near(Dx[i], v, `camera_info ${k} D[${i}]`));
    eq(msg.distortion_model, "plumb_bob", `camera_info ${k} model`);
  });
  topic("/scan", fox ? "foxglove.LaserScan" : "sensor_msgs/msg/LaserScan", F).forEach(({ t, msg }, k) => {
    eq(t, truth.scanTime(k), `scan ${k} log time`);
    eq(msg.ranges.length, truth.BEAMS, `scan ${k} beams`);
    for (let i = 0; i < truth.BEAMS; ++i) {
      const want = truth.scanRange(k, i);
      // JSON has no infinity: the Foxglove file writes null for a beam without a return.
      if (fox && !Number.isFinite(want)) eq(msg.ranges[i], null, `scan ${k} range ${i}`);
      else eq(msg.ranges[i], want, `scan ${k} range ${i}`);
    }
    if (fox) {
      near(msg.start_angle, -1.0, `scan ${k} start_angle`);
      near(msg.end_angle, -1.0 + 0.25 * (truth.BEAMS - 1), `scan ${k} end_angle`);
    } else {
      eq(msg.angle_min, -1.0, `scan ${k} angle_min`);
      eq(msg.angle_increment, 0.25, `scan ${k} angle_increment`);
      eq(msg.header.frame_id, "laser", `scan ${k} frame`);
    }
  });
  topic("/odom", fox ? "foxglove.PoseInFrame" : "nav_msgs/msg/Odometry", F).forEach(({ msg }, k) => {
    const o = truth.odomPose(k);
    const pose = fox ? msg.pose : msg.pose.pose;
    near(pose.position.x, o.x, `odom ${k} x`);
    near(pose.position.y, o.y, `odom ${k} y`);
    near(yawOf(pose.orientation), o.yaw, `odom ${k} yaw`);
    if (!fox) {
      near(msg.twist.twist.linear.x, o.v, `odom ${k} v`);
      near(msg.twist.twist.angular.z, o.omega, `odom ${k} omega`);
      eq(msg.child_frame_id, "base_link", `odom ${k} child`);
    }
  });
  topic("/cmd_vel", fox ? "fusion.Twist" : "geometry_msgs/msg/Twist", F).forEach(({ t, msg }, k) => {
    const c = truth.cmdVel(k);
    eq(t, truth.cmdTime(k), `cmd_vel ${k} log time`);
    near(msg.linear.x, c.v, `cmd_vel ${k} v`);
    near(msg.angular.z, c.omega, `cmd_vel ${k} omega`);
  });
  const tfs = topic("/tf_static", fox ? "foxglove.FrameTransforms" : "tf2_msgs/msg/TFMessage", 1)[0].msg.transforms;
  for (const s of truth.STATIC) {
    const tr = tfs.find((x) => (fox ? x.child_frame_id : x.child_frame_id) === s.child);
    if (!tr) fail(`/tf_static has no ${s.child}`);
    eq(fox ? tr.parent_frame_id : tr.header.frame_id, s.parent, `/tf_static ${s.child} parent`);
    const tt = fox ? tr.translation : tr.transform.translation, q = fox ? tr.rotation : tr.transform.rotation;
    near(tt.x, s.t[0], `/tf_static ${s.child} x`); near(tt.y, s.t[1], `${s.child} y`); near(tt.z, s.t[2], `${s.child} z`);
    const sign = Math.sign(q.w) === Math.sign(s.q.w) ? 1 : -1;  // q and -q are the same rotation
    for (const c of ["x", "y", "z", "w"]) near(sign * q[c], s.q[c], `/tf_static ${s.child} q.${c}`);
  }
  topic("/tf", fox ? "foxglove.FrameTransforms" : "tf2_msgs/msg/TFMessage", F);
  const grid = topic("/map", fox ? "foxglove.Grid" : "nav_msgs/msg/OccupancyGrid", 1)[0].msg;
  const cells = fox ? new Int8Array(bytesOf(grid.data)) : grid.data;
  eq(cells.length, truth.MAP_W * truth.MAP_H, "/map cells");
  for (let i = 0; i < cells.length; ++i) eq(cells[i], truth.mapCell(i), `/map cell ${i}`);
  near(fox ? grid.cell_size.x : grid.info.resolution, 0.5, "/map resolution", 1e-6);
  near((fox ? grid.pose : grid.info.origin).position.x, -1, "/map origin x");
  near((fox ? grid.pose : grid.info.origin).position.y, -0.5, "/map origin y");
  // The costmap layer the test put beside the log (3 x 2 cells, 0.1 m, origin (0.5, -0.5)).
  const layer = topic("/costmap/fused", fox ? "foxglove.Grid" : "nav_msgs/msg/OccupancyGrid", 1)[0].msg;
  const layerCells = fox ? Array.from(new Int8Array(bytesOf(layer.data))) : Array.from(layer.data);
  eq(JSON.stringify(layerCells), JSON.stringify([0, 100, -1, 100, 0, 0]), "/costmap/fused cells");
  eq(fox ? layer.column_count : layer.info.width, 3, "/costmap/fused width");
  eq(fox ? layer.frame_id : layer.header.frame_id, "map", "/costmap/fused frame");
  near((fox ? layer.pose : layer.info.origin).position.x, 0.5, "/costmap/fused origin x");
  if (fox) {
    eq(grid.column_count, truth.MAP_W, "/map columns");
    const path = topic("/path", "foxglove.PosesInFrame", 1)[0].msg;
    eq(path.frame_id, "odom", "/path frame");
    eq(path.poses.length, F, "/path poses");
    path.poses.forEach((p, k) => near(p.position.x, truth.odomPose(k).x, `/path ${k} x`));
    const fp = topic("/footprint", "foxglove.SceneUpdate", 1)[0].msg;
    eq(fp.entities[0].frame_id, "base_link", "/footprint frame");
    if (!(fp.entities[0].lines[0].points.length >= 4)) fail("/footprint has no outline");
  }
  let n = 0;
  for (const [name, t] of byTopic) {
    console.log(`  ${name} (${t.schema}): ${t.messages.length}`);
    n += t.messages.length;
  }
  console.log(`checked ${n} messages`);
}

main().catch((e) => fail(String(e.stack || e)));
