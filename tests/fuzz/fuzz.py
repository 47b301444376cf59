#!/usr/bin/env python3
"""Hostile-input fuzzing of the built tools (issue 20).

Seeds are made by the tools themselves (fusion-sim writes a short log, a calibration set and
its bag / MCAP by fusion-export), plus the map and world datasets. Each case copies one seed,
mutates one thing (a file's bytes, a CSV row, a YAML value or key, a PNG / PGM header, the file
system: missing, empty, oversized, a symlink loop, a name longer than the file system allows,
or a flag's value), runs one tool on it under a timeout and an address-space cap, and
classifies what happened:

  signal       the tool died of a signal
  timeout      the tool ran past --timeout
  memory-cap   an allocation failed under the address-space cap (bad_alloc, "out of memory")
  exit-1       exit code 1 (an internal failure, i.e. a bug) or any code outside 0..3
  message      an error that is not ONE line "<tool>: ..." naming a file, key or flag, or a line
               on stderr that is not the tool's own (libpng, OpenCV, rosbag)
  partial      a failed run left something behind (its --out or a temporary beside it)
  input        an input file changed (hashed before and after)
  sanitizer    AddressSanitizer or UBSan reported (the tools of scripts/sanitize.sh)

usage: fuzz.py --bin BUILD/bin --source REPO --work DIR [--cases N] [--seed S] [--jobs J]
               [--timeout SEC] [--mem-gb G] [--summary DIR] [--tools a,b]
Exit status: 0 no finding, 1 findings (listed in DIR/summary.{json,txt} with reproducers).
"""
import argparse
import concurrent.futures
import hashlib
import json
import os
import random
import re
import resource
import shutil
import signal
import subprocess
import sys
import time

INT64_MAX = 9223372036854775807

# --------------------------------------------------------------------------------------------
# Seeds


def run_quiet(cmd, cwd=None):
    r = subprocess.run(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        raise SystemExit("fuzz.py: making a seed failed: %s\n%s" % (" ".join(cmd), r.stderr))


def mcap_to_db3(mcap_path, db3_path):
    """A rosbag2 SQLite bag (.db3, the Humble schema with message_definitions) of an uncompressed
    MCAP's ROS 2 messages: the seed of the .db3 form, made from fusion-export's MCAP."""
    import sqlite3
    import struct
    data = open(mcap_path, "rb").read()
    schemas, channels, messages = {}, {}, []

    def string(buf, i):
        n = struct.unpack_from("<I", buf, i)[0]
        return buf[i + 4:i + 4 + n].decode(), i + 4 + n

    def records(buf, i, end):
        while i + 9 <= end:
            op, n = struct.unpack_from("<BQ", buf, i)
            body, i = buf[i + 9:i + 9 + n], i + 9 + n
            if op == 0x03:  # Schema: id, name, encoding, data
                sid = struct.unpack_from("<H", body, 0)[0]
                name, j = string(body, 2)
                enc, j = string(body, j)
                m = struct.unpack_from("<I", body, j)[0]
                schemas[sid] = (name, enc, body[j + 4:j + 4 + m].decode())
            elif op == 0x04:  # Channel: id, schema id, topic, message encoding
                cid, sid = struct.unpack_from("<HH", body, 0)
                topic, j = string(body, 4)
                channels[cid] = (topic, sid)
            elif op == 0x05:  # Message: channel, sequence, log time, publish time, data
                cid, _, log_time, _ = struct.unpack_from("<HIQQ", body, 0)
                messages.append((cid, log_time, body[22:]))
            elif op == 0x06:  # Chunk (uncompressed): its records
                comp, j = string(body, 28)
                if comp:
                    raise SystemExit("fuzz.py: mcap_to_db3 needs an uncompressed MCAP")
                m = struct.unpack_from("<Q", body, j)[0]
                records(body, j + 8, j + 8 + m)
    records(data, 8, len(data) - 8)
    if os.path.exists(db3_path):
        os.remove(db3_path)
    db = sqlite3.connect(db3_path)
    db.executescript(
        "CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);"
        "CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, metadata TEXT NOT NULL);"
        "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,"
        " serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);"
        "CREATE TABLE message_definitions(id INTEGER PRIMARY KEY, topic_type TEXT NOT NULL, encoding TEXT NOT NULL,"
        " encoded_message_definition TEXT NOT NULL, type_description_hash TEXT NOT NULL);"
        "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL,"
        " data BLOB NOT NULL);")
    db.execute("INSERT INTO schema VALUES (3, 'humble')")
    for cid, (topic, sid) in sorted(channels.items()):
        db.execute("INSERT INTO topics VALUES (?, ?, ?, 'cdr', '')", (cid, topic, schemas[sid][0]))
    for sid, (name, enc, text) in sorted(schemas.items()):
        db.execute("INSERT INTO message_definitions VALUES (?, ?, ?, ?, '')", (sid, name, enc, text))
    for k, (cid, t, payload) in enumerate(messages):
        db.execute("INSERT INTO messages VALUES (?, ?, ?, ?)", (k + 1, cid, t, payload))
    db.commit()
    db.close()
    if not messages:
        raise SystemExit("fuzz.py: mcap_to_db3: no message in " + mcap_path)


def make_seeds(bin_dir, source, seeds):
    """The seed inputs, made afresh by the tools under test (a few seconds)."""
    if os.path.exists(seeds):
        shutil.rmtree(seeds)
    os.makedirs(seeds)
    b = lambda t: os.path.join(bin_dir, t)
    world = os.path.join(source, "datasets", "worlds", "paper_room_5m.yaml")
    run_quiet([b("fusion-sim"), "--world", world, "--out", os.path.join(seeds, "log"), "--timeout", "1.5",
               "--depth-decimation", "8", "--depth-every", "6", "-q", "--prediction", "off"])
    # Only what the readers read: keep the seed small (each case copies it).
    for extra in ("costmap", "run.png", "details.json", "planner_events.csv"):
        p = os.path.join(seeds, "log", extra)
        if os.path.isdir(p):
            shutil.rmtree(p)
        elif os.path.exists(p):
            os.remove(p)
    run_quiet([b("fusion-sim"), "calibration-set", "--out", os.path.join(seeds, "calib"), "--truth",
               os.path.join(seeds, "calib_truth"), "--instants", "3", "--quiet"])
    # The calibration set's result and truth: the --intrinsics and calibration-error inputs.
    run_quiet([b("fusion-calibrate"), "--log", os.path.join(seeds, "calib"), "--reference", "ref", "--cameras",
               "cam_left,cam_right", "--out", os.path.join(seeds, "calibrated"), "--quiet", "--figure-views", "0"])
    shutil.copy(os.path.join(seeds, "calibrated", "camchain.yaml"), os.path.join(seeds, "camchain.yaml"))
    shutil.copy(os.path.join(seeds, "calibrated", "calibration.yaml"), os.path.join(seeds, "calibration.yaml"))
    shutil.copy(os.path.join(seeds, "calib_truth", "truth.yaml"), os.path.join(seeds, "truth.yaml"))
    shutil.rmtree(os.path.join(seeds, "calibrated"))
    shutil.rmtree(os.path.join(seeds, "calib_truth"))
    run_quiet([b("fusion-sim"), "lidar-calibration-set", "--out", os.path.join(seeds, "lidar_set"), "--truth",
               os.path.join(seeds, "lidar_truth"), "--instants", "4", "--quiet"])
    shutil.rmtree(os.path.join(seeds, "lidar_truth"))
    with open(os.path.join(seeds, "charuco.yaml"), "w") as f:
        f.write("target_type: charuco\ndictionary: DICT_4X4_50\nrows: 5\ncols: 7\n"
                "square_length: 0.04\nmarker_length: 0.03\n")
    if os.path.exists(b("fusion-export")):
        run_quiet([b("fusion-export"), "--log", os.path.join(seeds, "log"), "--out", os.path.join(seeds, "log.bag"),
                   "--quiet", "--compression", "none"])
        run_quiet([b("fusion-export"), "--log", os.path.join(seeds, "log"), "--out", os.path.join(seeds, "log.mcap"),
                   "--quiet", "--compression", "none"])
        mcap_to_db3(os.path.join(seeds, "log.mcap"), os.path.join(seeds, "log.db3"))
        # The topic mapping fusion-import prints (for --topics).
        r = subprocess.run([b("fusion-import"), "--bag", os.path.join(seeds, "log.bag"), "--out",
                            os.path.join(seeds, "imported")], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if r.returncode != 0:
            raise SystemExit("fuzz.py: making a seed failed: fusion-import\n" + r.stderr)
        with open(os.path.join(seeds, "topics.yaml"), "w") as f:
            f.write("".join(l + "\n" for l in r.stdout.split("\n") if l and not l.startswith("#")))
        shutil.rmtree(os.path.join(seeds, "imported"))
    shutil.copy(os.path.join(source, "datasets", "maps", "depot.yaml"), os.path.join(seeds, "depot.yaml"))
    shutil.copy(os.path.join(source, "datasets", "maps", "depot.pgm"), os.path.join(seeds, "depot.pgm"))
    shutil.copy(world, os.path.join(seeds, "world.yaml"))
    with open(os.path.join(seeds, "plan.yaml"), "w") as f:
        f.write("dwa:\n  max_vel_x: 0.5\n  robot_radius_m: 0.25\nnavigator:\n  lookahead_m: 1.5\n")


# --------------------------------------------------------------------------------------------
# Tools: each form names the seed entries it copies, the command (with {in} = the case's input
# folder and {out} = its output path) and the files worth mutating.

FORMS = [
    # name, tool, seed entries copied, argv template, files to mutate (globs under {in})
    ("project", "fusion-project", ["log"], ["--log", "{in}/log", "--out", "{out}", "--quiet"],
     ["log/rig.yaml", "log/laser/data.csv", "log/cam_left/data.csv", "log/cam_left/data/*.png", "log/pose/data.csv",
      "log/odom/data.csv"]),
    ("project-costmap", "fusion-project", ["log"],
     ["--log", "{in}/log", "--out", "{out}", "--quiet", "--costmap", "--tracks"],
     ["log/map/map.yaml", "log/map/map.pgm", "log/laser/data.csv", "log/rig.yaml", "log/cam_right/data/*.png"]),
    ("plan", "fusion-plan", ["log", "plan.yaml"],
     ["--log", "{in}/log", "--goal", "2,0", "--out", "{out}", "--quiet", "--config", "{in}/plan.yaml"],
     ["log/rig.yaml", "log/laser/data.csv", "log/odom/data.csv", "log/pose/data.csv", "log/cmd_vel/data.csv",
      "log/map/map.yaml", "log/map/map.pgm", "plan.yaml", "log/cam_left/data/*.png"]),
    ("rig", "fusion-rig", ["log"], ["--rig", "{in}/log/rig.yaml", "--out", "{out}", "--quiet"], ["log/rig.yaml"]),
    ("calibrate", "fusion-calibrate", ["calib"],
     ["--log", "{in}/calib", "--reference", "ref", "--cameras", "cam_left,cam_right", "--out", "{out}", "--quiet",
      "--figure-views", "0"],
     ["calib/rig.yaml", "calib/target.yaml", "calib/cam_left/data.csv", "calib/ref/data.csv",
      "calib/cam_left/data/*.png"]),
    ("calibrate-intrinsics", "fusion-calibrate", ["calib", "camchain.yaml"],
     ["--log", "{in}/calib", "--reference", "ref", "--cameras", "cam_left,cam_right", "--out", "{out}", "--quiet",
      "--figure-views", "0", "--intrinsics", "{in}/camchain.yaml"],
     ["camchain.yaml"]),
    ("calibrate-lidar", "fusion-calibrate", ["lidar_set"],
     ["lidar", "--log", "{in}/lidar_set", "--camera", "cam_left", "--laser", "laser", "--board-border", "0.14",
      "--out", "{out}", "--quiet"],
     ["lidar_set/rig.yaml", "lidar_set/target.yaml", "lidar_set/laser/data.csv", "lidar_set/cam_left/data.csv",
      "lidar_set/cam_left/data/*.png"]),
    ("calibration-error", "fusion-sim", ["calibration.yaml", "truth.yaml"],
     ["calibration-error", "--calibration", "{in}/calibration.yaml", "--truth", "{in}/truth.yaml", "--json",
      "{out}.json"],
     ["calibration.yaml", "truth.yaml"]),
    ("calibrate-charuco", "fusion-calibrate", ["calib", "charuco.yaml"],
     ["--log", "{in}/calib", "--reference", "ref", "--cameras", "cam_left,cam_right", "--out", "{out}", "--quiet",
      "--figure-views", "0", "--target", "{in}/charuco.yaml"],
     ["charuco.yaml"]),
    ("sim-map", "fusion-sim", ["depot.yaml", "depot.pgm"],
     ["--map", "{in}/depot.yaml", "--start", "2,2,0", "--goal", "4,2", "--out", "{out}", "-q", "--timeout", "1",
      "--no-depth-log", "--planner", "lidar"],
     ["depot.yaml", "depot.pgm"]),
    ("sim-world", "fusion-sim", ["world.yaml"],
     ["--world", "{in}/world.yaml", "--out", "{out}", "-q", "--timeout", "1", "--no-depth-log", "--planner", "lidar"],
     ["world.yaml"]),
    ("sim-planner-config", "fusion-sim", ["world.yaml", "plan.yaml"],
     ["--world", "{in}/world.yaml", "--out", "{out}", "-q", "--timeout", "1", "--no-depth-log", "--planner", "lidar",
      "--planner-config", "{in}/plan.yaml"],
     ["plan.yaml"]),
    ("rig-optical", "fusion-rig", [], ["optical-rpy", "--tilt-up-deg", "15"], []),
    ("import-topics", "fusion-import", ["log.bag", "topics.yaml"],
     ["--bag", "{in}/log.bag", "--out", "{out}", "--quiet", "--topics", "{in}/topics.yaml"], ["topics.yaml"]),
    ("export", "fusion-export", ["log"], ["--log", "{in}/log", "--out", "{out}.bag", "--quiet"],
     ["log/rig.yaml", "log/laser/data.csv", "log/odom/data.csv", "log/cam_left/data/*.png", "log/map/map.yaml"]),
    ("import", "fusion-import", ["log.bag"], ["--bag", "{in}/log.bag", "--out", "{out}", "--quiet"], ["log.bag"]),
    ("import-mcap", "fusion-import", ["log.mcap"], ["--bag", "{in}/log.mcap", "--out", "{out}", "--quiet"],
     ["log.mcap"]),
    ("import-db3", "fusion-import", ["log.db3"], ["--bag", "{in}/log.db3", "--out", "{out}", "--quiet"],
     ["log.db3"]),
]

# Absurd values per flag, for the flag mutations: (form, flag, values).
ABSURD = ["nan", "inf", "-inf", "-1", "0", "1e308", "-1e308", "1e-320", "", "x", "1e9", "9223372036854775807",
          "nan,nan", "inf,0", "1,2,3,4,5", "--", "1e400"]
FLAGS = {
    "project": ["--min-height", "--max-height", "--max-age", "--range-min", "--range-max", "--min-support",
                "--edge-jump", "--voxel", "--cameras", "--scan"],
    "project-costmap": ["--resolution", "--window", "--costmap-every"],
    "plan": ["--goal", "--rate", "--layers"],
    "rig": ["--min-height", "--max-height", "--camera-range", "--figure-range"],
    "calibrate": ["--sync-tolerance-ms", "--figure-views", "--reference", "--cameras", "--pnp", "--loss"],
    "sim-map": ["--start", "--goal", "--robot-radius", "--v-max", "--timeout", "--success-radius", "--seed",
                "--robot-height"],
    "sim-world": ["--robot-radius", "--v-max", "--timeout", "--depth-decimation", "--depth-every", "--png-level",
                  "--drive", "--seed"],
    "export": ["--time-offset", "--compression", "--map-frame"],
    "rig-optical": ["--tilt-up-deg", "--yaw-left-deg", "--roll-deg", "--body-rpy"],
    "import": [],
}

# --------------------------------------------------------------------------------------------
# Mutations. Each returns a short description; `flag_named` says which text the message must name.

NUMS = ["nan", "inf", "-inf", "1e308", "-1e308", "0", "-1", "1e-300", "9223372036854775807",
        "-9223372036854775808", "18446744073709551616", "1e19", "x", "", "0x10", "1,2"]


def mutate_bytes(rng, path):
    data = bytearray(open(path, "rb").read())
    kind = rng.choice(["flip", "flip", "truncate", "insert", "zero-run", "header-flip"])
    if not data:
        kind = "insert"
    if kind == "flip":
        for _ in range(rng.randint(1, 8)):
            i = rng.randrange(len(data))
            data[i] ^= 1 << rng.randrange(8)
    elif kind == "header-flip":  # the first 64 bytes: magic numbers, IHDR, headers, lengths
        for _ in range(rng.randint(1, 3)):
            i = rng.randrange(min(64, len(data)))
            data[i] = rng.choice([0, 0xFF, 0x7F, 0x80, data[i] ^ 0xFF])
    elif kind == "truncate":
        data = data[:rng.randrange(len(data))]
    elif kind == "insert":
        i = rng.randrange(len(data) + 1)
        data[i:i] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 16)))
    else:
        i = rng.randrange(len(data))
        n = rng.randint(4, 64)
        data[i:i + n] = b"\xff" * min(n, len(data) - i)
    open(path, "wb").write(bytes(data))
    return "bytes %s" % kind


def mutate_png(rng, path):
    data = bytearray(open(path, "rb").read())
    if len(data) < 33 or data[:8] != b"\x89PNG\r\n\x1a\n":
        return mutate_bytes(rng, path)
    kind = rng.choice(["width", "height", "depth", "colour", "crc", "idat", "reencode", "reencode"])
    if kind == "reencode":  # a well-formed PNG of another size, depth or colour type
        import struct
        import zlib
        w, h = rng.choice([1, 2, 7, 106, 212, 300]), rng.choice([1, 3, 60, 120, 240])
        depth, colour = rng.choice([(8, 0), (16, 0), (8, 2), (8, 6), (16, 2), (8, 4), (1, 0)])
        channels = {0: 1, 2: 3, 4: 2, 6: 4}[colour]
        row = (w * channels * depth + 7) // 8
        value = rng.choice([0, 1, 255])
        raw = b"".join(b"\x00" + bytes([value]) * row for _ in range(h))
        chunk = lambda t, d: struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
        data = bytearray(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, depth, colour, 0, 0, 0)) +
                         chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))
        open(path, "wb").write(bytes(data))
        return "png reencode %dx%d depth %d colour %d" % (w, h, depth, colour)
    if kind in ("width", "height"):
        off = 16 if kind == "width" else 20
        data[off:off + 4] = rng.choice([0, 1, 65535, 0x7FFFFFFF, 0xFFFFFFFF, 30000]).to_bytes(4, "big")
    elif kind == "depth":
        data[24] = rng.choice([0, 1, 3, 7, 8, 16, 32, 255])
    elif kind == "colour":
        data[25] = rng.choice([0, 1, 2, 3, 4, 6, 7, 255])
    elif kind == "crc":
        data[29] ^= 0xFF
    else:
        i = rng.randrange(33, len(data))
        data[i] ^= 0xFF
    open(path, "wb").write(bytes(data))
    return "png %s" % kind


def mutate_pgm(rng, path):
    data = open(path, "rb").read()
    m = re.match(rb"(P5\s+(?:#[^\n]*\n\s*)*)(\d+)(\s+)(\d+)(\s+)(\d+)", data)
    if not m:
        return mutate_bytes(rng, path)
    w, h, mx = m.group(2), m.group(4), m.group(6)
    kind = rng.choice(["width", "height", "maxval", "magic"])
    big = rng.choice([b"0", b"1", b"30000", b"4294967296", b"99999999999999999999", b"-5"])
    if kind == "width":
        w = big
    elif kind == "height":
        h = big
    elif kind == "maxval":
        mx = rng.choice([b"0", b"65535", b"65536", b"1"])
    else:
        return mutate_bytes(rng, path)
    data = m.group(1) + w + m.group(3) + h + m.group(5) + mx + data[m.end():]
    open(path, "wb").write(data)
    return "pgm %s" % kind


def mutate_csv(rng, path):
    lines = open(path, "r", errors="replace").read().split("\n")
    while lines and lines[-1] == "":
        lines.pop()
    if len(lines) < 2:
        return mutate_bytes(rng, path)
    kind = rng.choice(["value", "value", "timestamp", "timestamp", "columns", "backwards", "duplicate", "no-header",
                       "blank-line", "huge-row", "shift-all", "column", "column"])
    r = rng.randrange(1, len(lines))
    cells = lines[r].split(",")
    desc = kind
    if kind == "value":
        c = rng.randrange(len(cells))
        cells[c] = rng.choice(NUMS)
        lines[r] = ",".join(cells)
        desc = "value row %d col %d = %r" % (r + 1, c + 1, cells[c])
    elif kind == "timestamp":
        cells[0] = rng.choice([str(INT64_MAX), str(INT64_MAX - 1), "-1", "-9223372036854775808",
                               "9223372036854775808", "1e18", "0", str(rng.randrange(10**19))])
        lines[r] = ",".join(cells)
        desc = "timestamp row %d = %s" % (r + 1, cells[0])
    elif kind == "columns":
        if rng.random() < 0.5 and len(cells) > 1:
            cells = cells[:rng.randrange(1, len(cells))]
        else:
            cells += ["1"] * rng.randint(1, 3)
        lines[r] = ",".join(cells)
    elif kind == "backwards" and len(lines) > 2:
        i = rng.randrange(1, len(lines) - 1)
        lines[i], lines[i + 1] = lines[i + 1], lines[i]
    elif kind == "duplicate":
        lines.insert(r, lines[r])
    elif kind == "no-header":
        lines = lines[1:]
    elif kind == "blank-line":
        lines.insert(r, "")
    elif kind == "huge-row":
        cells += ["1"] * 200000
        lines[r] = ",".join(cells)
    elif kind == "column":  # one column of every row set to an extreme but finite value
        c = rng.randrange(1, max(2, len(cells)))
        v = rng.choice(["1e300", "-1e300", "1e-300", "1e30", "0", "-0", "1e9", "6.3", "-6.3", "100000"])
        for i in range(1, len(lines)):
            row = lines[i].split(",")
            if c < len(row):
                row[c] = v
                lines[i] = ",".join(row)
        desc = "column %d = %s in every row" % (c + 1, v)
    elif kind == "shift-all":  # every timestamp near the end of int64
        base = INT64_MAX - rng.choice([0, 10**9, 10**12])
        first = None
        for i in range(1, len(lines)):
            c = lines[i].split(",")
            try:
                t = int(c[0])
            except ValueError:
                continue
            first = t if first is None else first
            c[0] = str(min(INT64_MAX, base + (t - first)))
            lines[i] = ",".join(c)
    open(path, "w").write("\n".join(lines) + "\n")
    return "csv " + desc


YAML_VALUES = ["nan", ".nan", ".inf", "-.inf", "1e308", "-1e308", "0", "-1", "1", "100000", "1e-9",
               "2147483648", "9223372036854775807", "[]", "{}", "[1, 2]", "~", "''", "x", "!!binary AAAA",
               "[.nan, .nan, .nan]", "[1e308, 1e308]", "*undefined_alias"]


def mutate_yaml(rng, path):
    text = open(path, "r", errors="replace").read()
    lines = text.split("\n")
    kind = rng.choice(["value", "value", "value", "complex-key", "drop-line", "unknown-key", "alias-bomb",
                       "deep", "tab", "duplicate-key", "bytes"])
    if kind == "bytes":
        return mutate_bytes(rng, path)
    vals = [i for i, l in enumerate(lines) if re.match(r"^\s*-?\s*[A-Za-z_][\w.]*\s*:\s*\S", l)]
    desc = kind
    if kind == "value" and vals:
        i = rng.choice(vals)
        m = re.match(r"^(\s*-?\s*[A-Za-z_][\w.]*\s*:\s*)(.*)$", lines[i])
        v = rng.choice(YAML_VALUES)
        lines[i] = m.group(1) + v
        desc = "value line %d = %s" % (i + 1, lines[i].strip())
    elif kind == "complex-key":
        lines.append("? [a, b]\n: 1")
    elif kind == "drop-line" and lines:
        i = rng.randrange(len(lines))
        desc = "drop line %d" % (i + 1)
        del lines[i]
    elif kind == "unknown-key":
        lines.append("zzz_unknown: 1")
    elif kind == "alias-bomb":
        bomb = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
        for k in range(1, 9):
            bomb.append("a%d: &a%d [%s]" % (k, k, ", ".join(["*a%d" % (k - 1)] * 10)))
        lines = bomb + lines
    elif kind == "deep":
        lines.append("deep: " + "[" * 5000 + "]" * 5000)
    elif kind == "tab":
        lines.insert(rng.randrange(len(lines) + 1), "\tkey: 1")
    elif kind == "duplicate-key" and vals:
        i = rng.choice(vals)
        lines.insert(i, lines[i])
    open(path, "w").write("\n".join(lines))
    return "yaml " + desc


def mutate_fs(rng, path, case_dir):
    kind = rng.choice(["missing", "empty", "oversized", "loop", "long-name", "directory", "dev-zero"])
    if os.path.isdir(path) and not os.path.islink(path):
        shutil.rmtree(path)
    elif os.path.lexists(path):
        os.remove(path)
    if kind == "missing":
        pass
    elif kind == "empty":
        open(path, "w").close()
    elif kind == "oversized":  # 17 MiB of a plausible first line
        with open(path, "wb") as f:
            f.write(b"#" + b"a" * (17 << 20) + b"\n")
    elif kind == "loop":
        os.symlink(os.path.basename(path), path)  # a link to itself: ELOOP
    elif kind == "long-name":
        os.symlink(os.path.join(os.path.dirname(path), "n" * 300, os.path.basename(path)), path)
    elif kind == "directory":
        os.makedirs(path)
    elif kind == "dev-zero":
        os.symlink("/dev/zero", path)
    return "fs " + kind


def pick_file(rng, case_in, patterns):
    import glob
    pattern = rng.choice(patterns)
    files = sorted(glob.glob(os.path.join(case_in, pattern)))
    if not files:
        return None
    return files[rng.randrange(len(files))]


def make_case(rng, form, case_in, out):
    """Mutates the case's inputs or argv; returns (argv, description, names the message may use)."""
    name, tool, _, argv_t, files = form
    argv = [a.replace("{in}", case_in).replace("{out}", out) for a in argv_t]
    names = []
    r = rng.random()
    if (r < 0.12 or not files) and FLAGS.get(name):  # an absurd flag value
        flag = rng.choice(FLAGS[name])
        value = rng.choice(ABSURD)
        if flag in argv:
            argv[argv.index(flag) + 1] = value
        else:
            argv += [flag, value]
        return argv, "flag %s %r" % (flag, value), [flag]
    if r < 0.17 and out in argv or (name == "export" and r < 0.17):  # --out itself hostile
        kind = rng.choice(["loop", "long-name", "long-parent", "file-parent"])
        target = out + (".bag" if name == "export" else "")
        if kind == "loop":
            os.symlink(os.path.basename(target), target)
        elif kind == "long-name":
            target = os.path.join(os.path.dirname(target), "o" * 300)
        elif kind == "long-parent":
            target = os.path.join(os.path.dirname(target), "p" * 256, "out")
        else:
            open(os.path.join(os.path.dirname(target), "plain"), "w").close()
            target = os.path.join(os.path.dirname(target), "plain", "out")
        i = argv.index(out if name != "export" else out + ".bag")
        argv[i] = target
        return argv, "--out %s" % kind, ["--out", "out", "plain", os.path.basename(target)[:20]]
    path = pick_file(rng, case_in, files)
    if path is None:
        return argv, "unmutated", []
    rel = os.path.relpath(path, case_in)
    names = [rel, os.path.basename(path), os.path.basename(os.path.dirname(path))]
    if r < 0.27:
        return argv, "%s: %s" % (rel, mutate_fs(rng, path, case_in)), names
    descs = ["%s: %s" % (rel, mutate_content(rng, path))]
    while rng.random() < 0.3 and len(descs) < 3:  # sometimes a second and third mutation
        other = pick_file(rng, case_in, files)
        if other is None or os.path.islink(other) or not os.path.isfile(other):
            break
        rel2 = os.path.relpath(other, case_in)
        names += [rel2, os.path.basename(other), os.path.basename(os.path.dirname(other))]
        descs.append("%s: %s" % (rel2, mutate_content(rng, other)))
    return argv, "; ".join(descs), names


def mutate_db3(rng, path):
    """A rosbag2 SQLite bag changed through SQL: what a damaged or foreign writer leaves."""
    import sqlite3
    db = sqlite3.connect(path)
    ids = [r[0] for r in db.execute("SELECT id FROM messages")]
    mid = rng.choice(ids) if ids else 1
    edits = [
        ("a message's data cut to %d bytes", lambda n: db.execute(
            "UPDATE messages SET data = substr(data, 1, ?) WHERE id = ?", (n, mid)), lambda: rng.choice([0, 1, 4, 9, 40])),
        ("a message's timestamp set to %s", lambda v: db.execute(
            "UPDATE messages SET timestamp = ? WHERE id = ?", (v, mid)), lambda: rng.choice([-1, 0, INT64_MAX, -INT64_MAX])),
        ("a message's topic_id set to %d", lambda v: db.execute(
            "UPDATE messages SET topic_id = ? WHERE id = ?", (v, mid)), lambda: rng.choice([0, -1, 999, 2 ** 40])),
        ("a message's data set to %d random bytes", lambda n: db.execute(
            "UPDATE messages SET data = ? WHERE id = ?", (bytes(rng.getrandbits(8) for _ in range(n)), mid)),
         lambda: rng.choice([4, 64, 4096])),
        ("every topic's type set to '%s'", lambda v: db.execute("UPDATE topics SET type = ?", (v,)),
         lambda: rng.choice(["", "x", "sensor_msgs/msg/NoSuch", "sensor_msgs/msg/LaserScan"])),
        ("every topic's serialization_format set to '%s'", lambda v: db.execute(
            "UPDATE topics SET serialization_format = ?", (v,)), lambda: rng.choice(["", "json", "cdr2"])),
        ("table %s dropped", lambda t: db.execute("DROP TABLE " + t), lambda: rng.choice(
            ["messages", "topics", "message_definitions"])),
        ("the message definitions set to '%s'", lambda v: db.execute(
            "UPDATE message_definitions SET encoded_message_definition = ?", (v,)), lambda: rng.choice(
            ["", "int32 x", "garbage ===", "uint8[4294967295] data"])),
        ("a message's data set to NULL-free text '%s'", lambda v: db.execute(
            "UPDATE messages SET data = ? WHERE id = ?", (v, mid)), lambda: rng.choice(["", "abc"])),
    ]
    what, apply, value = rng.choice(edits)
    v = value()
    try:
        apply(v)
        db.commit()
    finally:
        db.close()
    return what % (v,)


def mutate_content(rng, path):
    if path.endswith(".db3"):
        desc = None
        if rng.random() < 0.6:
            try:
                desc = mutate_db3(rng, path)
            except Exception:  # an earlier mutation of this case broke the file: bytes then
                desc = None
        if desc is None:
            desc = mutate_bytes(rng, path)
    elif path.endswith(".png"):
        desc = mutate_png(rng, path) if rng.random() < 0.6 else mutate_bytes(rng, path)
    elif path.endswith(".pgm"):
        desc = mutate_pgm(rng, path) if rng.random() < 0.5 else mutate_bytes(rng, path)
    elif path.endswith(".csv"):
        desc = mutate_csv(rng, path) if rng.random() < 0.85 else mutate_bytes(rng, path)
    elif path.endswith(".yaml"):
        desc = mutate_yaml(rng, path)
    else:
        desc = mutate_bytes(rng, path)
    return desc


# --------------------------------------------------------------------------------------------
# Running and judging one case


def hash_tree(root, skip):
    h = {}
    for d, dirs, files in os.walk(root):
        if os.path.abspath(d).startswith(skip):
            continue
        for f in files:
            p = os.path.join(d, f)
            if p.startswith(skip) or os.path.islink(p):
                continue
            try:
                with open(p, "rb") as fh:
                    h[p] = hashlib.sha1(fh.read()).hexdigest()
            except OSError:
                pass
    return h


def limit(mem_bytes):
    def apply():
        if mem_bytes > 0:  # 0: no cap (AddressSanitizer reserves terabytes of address space)
            resource.setrlimit(resource.RLIMIT_AS, (mem_bytes, mem_bytes))
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
        os.setsid()
    return apply


# Text of a library or runtime inside the tool's own line (its own lines start "<tool>: ").
STRAY = re.compile(r"libpng|OpenCV\(|cv::|\[ WARN|\[ERROR|terminate called|what\(\)|Assertion|yaml-cpp|\x1b\[")
NAMED = re.compile(r"(/|\.yaml|\.csv|\.png|\.pgm|\.bag|\.mcap|\.db3|--[a-z]|\b[a-z_]+\.[a-z_]+\b|:\d+)")


def judge(tool, rc, stderr, elapsed, timed_out, names, known=()):
    """The finding classes of one run (empty: none); ["known"] for a known sanitizer report."""
    found = []
    if any(re.search(k, stderr) for k in known):
        return ["known"]
    lines = [l for l in stderr.split("\n") if l.strip()]
    if timed_out:
        return ["timeout"]
    if re.search(r"AddressSanitizer|LeakSanitizer|runtime error:|UndefinedBehaviorSanitizer", stderr):
        found.append("sanitizer")
    if re.search(r"bad_alloc|out of memory|Cannot allocate|Insufficient memory|failed to allocate", stderr, re.I):
        found.append("memory-cap")
    if rc < 0:
        found.append("signal")
        return found
    if rc not in (0, 2, 3):
        found.append("exit-1")
    own = [l for l in lines if l.startswith(tool + ":")]
    stray = [l for l in lines if not l.startswith(tool + ":")]
    if stray or any(STRAY.search(l) for l in own):
        found.append("message")
    elif rc in (2, 3):
        errors = [l for l in own if not l.startswith(tool + ": warning:")]
        if len(errors) != 1:
            found.append("message")
        elif rc == 2:  # exit 3 says what is missing; exit 2 names the file, key or flag
            text = errors[0][len(tool) + 1:]
            if not (any(n and n in text for n in names) or NAMED.search(text)):
                found.append("message")
    return found


def run_case(args, index):
    rng = random.Random("%d:%d" % (args.seed, index))
    forms = [f for f in FORMS if os.path.exists(os.path.join(args.bin, f[1]))
             and (not args.tools or f[0] in args.tools or f[1] in args.tools)]
    form = forms[rng.randrange(len(forms))]
    case_dir = os.path.join(args.work, "cases", "%06d" % index)
    if os.path.exists(case_dir):
        shutil.rmtree(case_dir)
    case_in = os.path.join(case_dir, "in")
    os.makedirs(case_in)
    for entry in form[2]:
        src = os.path.join(args.work, "seeds", entry)
        dst = os.path.join(case_in, entry)
        if os.path.isdir(src):
            shutil.copytree(src, dst, symlinks=True)
        else:
            shutil.copy(src, dst)
    out = os.path.join(case_dir, "out")
    argv, desc, names = make_case(rng, form, case_in, out)
    before = hash_tree(case_in, out)
    listing_before = set(os.listdir(case_dir))
    cmd = [os.path.join(args.bin, form[1])] + argv
    t0 = time.time()
    timed_out = False
    p = subprocess.Popen(cmd, cwd=case_dir, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         stdin=subprocess.DEVNULL, preexec_fn=limit(int(args.mem_gb * (1 << 30))))
    try:
        _, err = p.communicate(timeout=args.timeout)
    except subprocess.TimeoutExpired:
        timed_out = True
        os.killpg(p.pid, signal.SIGKILL)
        _, err = p.communicate()
    elapsed = time.time() - t0
    stderr = err.decode("utf-8", "replace")
    rc = p.returncode
    found = judge(form[1], rc, stderr, elapsed, timed_out, names, args.known_sanitizer)
    known = found == ["known"]
    if known:
        found = []
    if rc != 0 and not timed_out and not known:  # a run a sanitizer stopped leaves what it leaves
        left = set(os.listdir(case_dir)) - listing_before
        left |= {e for e in listing_before if e.startswith("out") and os.path.isdir(os.path.join(case_dir, e))
                 and not os.path.islink(os.path.join(case_dir, e))}
        left = {e for e in left if e not in ("in", "plain")}
        if left:
            found.append("partial")
    if hash_tree(case_in, out) != before:
        found.append("input")
    result = {"case": index, "form": form[0], "tool": form[1], "mutation": desc, "rc": rc, "known": known,
              "seconds": round(elapsed, 3), "findings": found, "stderr": stderr[-2000:],
              "command": " ".join("'%s'" % a if (" " in a or not a) else a for a in cmd)}
    if found:
        keep = os.path.join(args.work, "findings", "%06d" % index)
        if os.path.exists(keep):
            shutil.rmtree(keep)
        # The reproducer: the mutated inputs (as they were before the run) and the command.
        shutil.copytree(case_dir, keep, symlinks=True)
        with open(os.path.join(keep, "repro.sh"), "w") as f:
            f.write("#!/bin/sh\n# %s %s: %s\ncd \"$(dirname \"$0\")\" && rm -rf out out.bag && \\\n  %s\n" %
                    (form[0], desc, ", ".join(found),
                     result["command"].replace(case_dir, ".")))
        result["reproducer"] = keep
    shutil.rmtree(case_dir, ignore_errors=True)
    return result


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", required=True)
    ap.add_argument("--source", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--cases", type=int, default=300)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--timeout", type=float, default=20.0)
    ap.add_argument("--mem-gb", type=float, default=4.0, help="address-space cap per run, GB (0: none)")
    ap.add_argument("--tools", default="", help="comma-separated forms or tools (default: all)")
    ap.add_argument("--known-sanitizer", action="append", default=[],
                    help="regex of a known, reported sanitizer report: such runs are counted, not findings")
    ap.add_argument("--verbose", action="store_true")
    args = ap.parse_args()
    args.bin = os.path.abspath(args.bin)
    args.work = os.path.abspath(args.work)
    args.tools = [t for t in args.tools.split(",") if t]
    os.makedirs(args.work, exist_ok=True)
    if os.path.exists(os.path.join(args.work, "findings")):
        shutil.rmtree(os.path.join(args.work, "findings"))
    make_seeds(args.bin, os.path.abspath(args.source), os.path.join(args.work, "seeds"))
    t0 = time.time()
    results = []
    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        for r in pool.map(lambda i: run_case(args, i), range(args.cases)):
            results.append(r)
            if args.verbose or r["findings"]:
                print("%6d %-18s rc=%-3s %-28s %s" % (r["case"], r["form"], r["rc"], ",".join(r["findings"]) or "ok",
                                                     r["mutation"]), flush=True)
                if r["findings"]:
                    print("       " + r["stderr"].strip().replace("\n", "\n       ")[:600], flush=True)
    elapsed = time.time() - t0
    classes = {}
    for r in results:
        for c in r["findings"]:
            classes[c] = classes.get(c, 0) + 1
    codes = {}
    for r in results:
        codes[str(r["rc"])] = codes.get(str(r["rc"]), 0) + 1
    known = sum(1 for r in results if r["known"])
    summary = {"cases": len(results), "seed": args.seed, "seconds": round(elapsed, 1),
               "findings_by_class": classes, "exit_codes": codes, "known_sanitizer_reports": known,
               "findings": [r for r in results if r["findings"]]}
    with open(os.path.join(args.work, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1)
    with open(os.path.join(args.work, "summary.txt"), "w") as f:
        f.write("%d cases (seed %d) in %.1f s; exit codes %s\n" % (len(results), args.seed, elapsed, codes))
        f.write("findings by class: %s\n" % (classes or "none"))
        if args.known_sanitizer:
            f.write("runs stopped by a known sanitizer report (%s): %d\n" % (" | ".join(args.known_sanitizer), known))
        for r in summary["findings"]:
            f.write("%6d %s [%s] rc=%s %s\n    %s\n    %s\n" % (r["case"], r["form"], ",".join(r["findings"]), r["rc"],
                                                             r["mutation"], r["stderr"].strip()[:400],
                                                             r.get("reproducer", "")))
    print("fuzz.py: %d cases (seed %d) in %.1f s; exit codes %s; findings %s%s; summary %s" %
          (len(results), args.seed, elapsed, codes, classes or "none",
           "; %d known sanitizer reports" % known if args.known_sanitizer else "", os.path.join(args.work, "summary.txt")))
    return 1 if summary["findings"] else 0


if __name__ == "__main__":
    sys.exit(main())
