// Writes the interop bags of tests/rosbag2 with independent npm packages: @mcap/core (container),
// @foxglove/rosmsg2-serialization (CDR), @foxglove/wasm-zstd and lz4js (chunk compression), and
// Debian's sqlite3 command for the rosbag2 SQLite bag. Prints one JSON line of facts the test
// needs (what the stream reader could read of the truncated file, the footers).
//
// usage: node write_bags.js OUTDIR
"use strict";

const fs = require("fs");
const path = require("path");
const { execFileSync } = require("child_process");
const { McapWriter, McapStreamReader } = require("@mcap/core");
const { parse } = require("@foxglove/rosmsg");
const { MessageWriter } = require("@foxglove/rosmsg2-serialization");
const zstd = require("@foxglove/wasm-zstd");
const lz4js = require("lz4js");
const truth = require("./truth");

class BufferWritable {
  constructor() { this.parts = []; this.size = 0n; }
  position() { return this.size; }
  async write(buffer) { this.parts.push(Buffer.from(buffer)); this.size += BigInt(buffer.byteLength); }
  bytes() { return Buffer.concat(this.parts); }
}

const writers = new Map();
function serialize(type, msg) {
  if (!writers.has(type)) writers.set(type, new MessageWriter(parse(truth.definition(type), { ros2: true })));
  return writers.get(type).writeMessage(msg);
}

// schemaOverride(topic, type) -> {encoding, data} replaces a topic's schema (the bad-schema file).
async function writeMcap(file, options, schemaOverride) {
  const w = new BufferWritable();
  const writer = new McapWriter({ writable: w, ...options });
  await writer.start({ profile: "ros2", library: "fusion interop test (@mcap/core)" });
  const channels = new Map();
  for (const [topic, type, t, msg] of truth.messages()) {
    if (!channels.has(topic)) {
      const schema = (schemaOverride && schemaOverride(topic, type)) || { encoding: "ros2msg", data: truth.definition(type) };
      const schemaId = await writer.registerSchema({ name: type, encoding: schema.encoding, data: Buffer.from(schema.data) });
      channels.set(topic, await writer.registerChannel({ topic, messageEncoding: "cdr", schemaId, metadata: new Map() }));
    }
    await writer.addMessage({ channelId: channels.get(topic), sequence: 0, logTime: t, publishTime: t, data: serialize(type, msg) });
  }
  await writer.end();
  const bytes = w.bytes();
  fs.writeFileSync(file, bytes);
  return bytes;
}

function footer(bytes) {
  const f = bytes.length - 8 - 29;
  return { summary_start: Number(bytes.readBigUInt64LE(f + 9)), summary_crc: bytes.readUInt32LE(f + 25) };
}

function writeSqliteBag(dir) {
  fs.rmSync(dir, { recursive: true, force: true });
  fs.mkdirSync(dir, { recursive: true });
  const db = path.join(dir, "sqlite_bag_0.db3");
  // rosbag2 Humble's schema (rosbag2_storage_default_plugins, sqlite_storage.cpp).
  let sql = "PRAGMA journal_mode=DELETE;\nBEGIN;\n" +
    "CREATE TABLE topics(id INTEGER PRIMARY KEY,name TEXT NOT NULL,type TEXT NOT NULL,serialization_format TEXT NOT NULL,offered_qos_profiles TEXT NOT NULL);\n" +
    "CREATE TABLE messages(id INTEGER PRIMARY KEY,topic_id INTEGER NOT NULL,timestamp INTEGER NOT NULL, data BLOB NOT NULL);\n" +
    "CREATE INDEX timestamp_idx ON messages (timestamp ASC);\n";
  const topics = new Map();
  const counts = new Map();
  let first = null, last = null;
  for (const [topic, type, t, msg] of truth.messages()) {
    if (!topics.has(topic)) {
      topics.set(topic, { id: topics.size + 1, type });
      sql += `INSERT INTO topics VALUES(${topics.size},'${topic}','${type}','cdr','');\n`;
    }
    counts.set(topic, (counts.get(topic) || 0) + 1);
    sql += `INSERT INTO messages(topic_id,timestamp,data) VALUES(${topics.get(topic).id},${t},X'${Buffer.from(serialize(type, msg)).toString("hex")}');\n`;
    first = first === null || t < first ? t : first;
    last = last === null || t > last ? t : last;
  }
  sql += "COMMIT;\n";
  execFileSync("sqlite3", [db], { input: sql });
  let yaml = "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: sqlite3\n" +
    "  duration:\n    nanoseconds: " + (last - first) + "\n  starting_time:\n    nanoseconds_since_epoch: " + first + "\n" +
    "  message_count: " + truth.messages().length + "\n  topics_with_message_count:\n";
  for (const [topic, { type }] of topics)
    yaml += `    - topic_metadata:\n        name: ${topic}\n        type: ${type}\n        serialization_format: cdr\n        offered_qos_profiles: ""\n      message_count: ${counts.get(topic)}\n`;
  yaml += "  compression_format: \"\"\n  compression_mode: \"\"\n  relative_file_paths:\n    - sqlite_bag_0.db3\n" +
    "  files:\n    - path: sqlite_bag_0.db3\n      starting_time:\n        nanoseconds_since_epoch: " + first +
    "\n      duration:\n        nanoseconds: " + (last - first) + "\n      message_count: " + truth.messages().length + "\n";
  fs.writeFileSync(path.join(dir, "metadata.yaml"), yaml);
}

async function main() {
  const out = process.argv[2];
  fs.mkdirSync(out, { recursive: true });
  await zstd.isLoaded;
  const facts = {};
  const zstdChunk = (data) => ({ compression: "zstd", compressedData: zstd.compress(data, 3) });
  const lz4Chunk = (data) => ({ compression: "lz4", compressedData: Uint8Array.from(lz4js.compress(data)) });

  facts.zstd = footer(await writeMcap(path.join(out, "zstd.mcap"), { compressChunk: zstdChunk }));
  facts.lz4 = footer(await writeMcap(path.join(out, "lz4.mcap"), { compressChunk: lz4Chunk }));
  facts.nosummary = footer(await writeMcap(path.join(out, "nosummary.mcap"), {
    compressChunk: zstdChunk, useStatistics: false, useSummaryOffsets: false, useChunkIndex: false,
    useMessageIndex: false, useAttachmentIndex: false, useMetadataIndex: false, repeatSchemas: false, repeatChannels: false,
  }));
  // Small chunks, then cut 35 % of the way in (inside the data section): the stream reader reads the complete chunks.
  const full = await writeMcap(path.join(out, "chunky.mcap"), { compressChunk: zstdChunk, chunkSize: 512 });
  const cut = full.subarray(0, Math.floor(full.length * 0.35));
  fs.writeFileSync(path.join(out, "truncated.mcap"), cut);
  facts.truncated = readableCountsSafe(cut);
  facts.truncated_bytes = cut.length;

  // Uncompressed chunks (CRC over the stored bytes), one byte of the first depth image changed.
  const plain = await writeMcap(path.join(out, "bad_crc.mcap"), {});
  const at = plain.indexOf("16UC1");
  plain[at + 1] ^= 0x01;  // "16UC1" -> "17UC1"
  fs.writeFileSync(path.join(out, "bad_crc.mcap"), plain);
  facts.bad_crc_byte = at + 1;

  // /scan's schema declares float64 ranges: a layout our decoder of LaserScan does not read.
  await writeMcap(path.join(out, "bad_schema.mcap"), { compressChunk: zstdChunk }, (topic, type) =>
    topic === "/scan" ? { encoding: "ros2msg", data: truth.definition(type).replace("float32[] ranges", "float64[] ranges") } : null);
  fs.writeFileSync(path.join(out, "not_mcap.mcap"), "this is a text file, not an MCAP recording\n");

  writeSqliteBag(path.join(out, "sqlite_bag"));
  console.log(JSON.stringify(facts));
}

// Messages per topic that @mcap/core's stream reader reads from a cut file: it returns no more
// records (not done) at the cut.
function readableCountsSafe(bytes) {
  const reader = new McapStreamReader({
    decompressHandlers: { zstd: (data, size) => zstd.decompress(data, Number(size)) },
  });
  reader.append(bytes);
  const channels = new Map();
  const counts = {};
  let error = null;
  try {
    for (let r; (r = reader.nextRecord()); ) {
      if (r.type === "Channel") channels.set(r.id, r.topic);
      if (r.type === "Message") {
        const topic = channels.get(r.channelId);
        counts[topic] = (counts[topic] || 0) + 1;
      }
    }
  } catch (e) {
    error = String(e.message || e);
  }
  return { counts, done: reader.done(), error };
}

main().catch((e) => {
  console.error(e);
  process.exit(1);
});
