#!/usr/bin/env python3
"""Runs every command line of the given Markdown files (and every example of the tools' --help)
the way a reader pastes them: from a copy of a fresh clone (the source tree linked into a temp
dir, no build/ or out/) after `scripts/demo.sh`, with the tools on PATH as README says.

What counts as a command line:
  * every line of a fenced block whose info string is `sh`, `bash` or `console` (a trailing `\\`
    joins lines; `#` lines are comments). A fenced block without an info string is an error:
    label it `text`, `yaml`, ... or `sh`, so that no command hides in an unlabelled block;
  * every inline code span in a table row that starts with a tool of BIN, `scripts/`,
    `build/bin/`, `bench/`, `cmake`, `ctest` or `export`;
  * a ```yaml block whose first line is `# file: PATH` must be the file PATH of the source tree
    (so that the guide's rig.yaml is the one its commands check);
  * every line of a tool's --help (and of its subcommands' --help) after "Example" that starts
    with the tool's name.

Each command runs with bash in the work dir and must exit 0. fusion_node lines run against a
rosmaster this script starts on a free loopback port: the node must be up after NODE_UP_S and
exit 0 on SIGINT. Lines that cannot run here are skipped by SKIPS (prefix -> reason), and every
skip is printed with its reason. Exit status: 0 all ran and passed, 1 otherwise.
"""
import argparse
import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

COMMAND_TIMEOUT_S = 900  # the longest README example (a closed-loop run) takes ~1 min on 2 cores
NODE_UP_S = 4.0          # a fusion_node line must still be running after this (seconds)
MASTER_UP_S = 20.0       # rosmaster must accept connections within this (seconds)

# Prefix of a command -> why it is not run here. Keep this list short and the reasons true.
SKIPS = [
    ("scripts/demo.sh", "ran first, as the prelude every other line relies on"),
    ("scripts/test.sh", "runs this whole test suite, this test among them"),
    ("scripts/setup.sh", "installs Debian packages (sudo) and rebuilds build/"),
    ("scripts/paper-experiments.sh", "hours: 4 scenarios x 2 planners x 10 seeds (results/paper-experiments.md)"),
    ("scripts/barn.sh", "hours: 300 BARN worlds (results/barn-2d.md)"),
    ("scripts/people-experiments.sh", "hours: 4 families x 2 planners x 2 predictions x 10 seeds (results/people-experiments.md)"),
    ("scripts/experiments.sh", "hours: the closed-loop experiment families (results/)"),
    ("scripts/fuzz.sh", "minutes to hours of mutated cases (the suite runs 240 of them: FuzzShortRun)"),
    ("scripts/sanitize.sh", "builds every tool with ASan + UBSan (~20 min) and fuzzes them (tests/fuzz/README.md)"),
    ("scripts/calib-imaging.sh", "minutes: renders and calibrates a set per seed and setting (~20 s each)"),
    ("ctest", "a test of this suite, which ctest runs itself"),
    ("build/bin/bench_", "a benchmark (minutes of timing runs; bench/README.md)"),
    ("bench/", "a benchmark (minutes of timing runs; bench/README.md)"),
    ("build/tests/", "a test of this suite, which ctest runs itself"),
    ("rqt_bag", "a GUI"),
]

TABLE_PREFIXES = ("scripts/", "build/bin/", "bench/", "cmake ", "ctest", "export ")


def md_commands(path, tools, source):
    """(line number, command) of a Markdown file, in document order."""
    out = []
    blocks = {}
    block_start = 0
    fence = None
    pending = ""
    pending_line = 0
    for n, raw in enumerate(path.read_text().splitlines(), 1):
        line = raw.rstrip()
        m = re.match(r"^\s*```(.*)$", line)
        if m:
            if fence is None:
                block_start = n
                info = m.group(1).strip()
                if not info:
                    raise SystemExit(f"{path}:{n}: fenced block without an info string: label it sh, text, yaml, ...")
                fence = info.split()[0]
            else:
                fence = None
            continue
        if fence is not None:
            if fence == "yaml":
                blocks.setdefault(block_start, []).append(raw)
                continue
            if fence not in ("sh", "bash", "console"):
                continue
            text = line.strip()
            if fence == "console":
                if not text.startswith("$ "):
                    continue
                text = text[2:]
            if not pending and (not text or text.startswith("#")):
                continue
            if not pending:
                pending_line = n
            if text.endswith("\\"):
                pending += text[:-1] + " "
                continue
            out.append((pending_line, pending + text))
            pending = ""
            continue
        if line.lstrip().startswith("|"):
            # The first cell names the row (a tool, a measurement); commands are in the others.
            cells = line.strip().strip("|").split("|")
            for span in re.findall(r"`([^`]+)`", "|".join(cells[1:])):
                first = span.split()[0] if span.split() else ""
                if first in tools or span.startswith(TABLE_PREFIXES) or span == "ctest":
                    out.append((n, span))
    for n, lines in blocks.items():
        m = re.match(r"^#\s*file:\s*(\S+)", lines[0].strip()) if lines else None
        if m:
            embedded = "\n".join(lines[1:]).strip()
            shipped_path = source / m.group(1)
            shipped = shipped_path.read_text() if shipped_path.exists() else None
            if shipped is None or shipped.strip() != embedded:
                raise SystemExit(f"{path}:{n}: the yaml block differs from {m.group(1)} (or it is missing)")
    return out


def help_commands(bin_dir, tools):
    """(tool, command) of every example in the tools' --help and their subcommands' --help."""
    out = []
    for tool in sorted(tools):
        pages = [[tool]]
        text = run_help([str(bin_dir / tool), "--help"])
        # CLI11 lists subcommands under "SUBCOMMANDS:" as "  name   description".
        in_subs = False
        for line in text.splitlines():
            if line.startswith("SUBCOMMANDS:") or line.startswith("Subcommands:"):
                in_subs = True
                continue
            if in_subs:
                m = re.match(r"^\s{2}(\S+)\s", line)
                if not m:
                    in_subs = False
                    continue
                pages.append([tool, m.group(1)])
        for page in pages:
            text = run_help([str(bin_dir / page[0])] + page[1:] + ["--help"])
            in_example = False
            pending = ""
            for line in text.splitlines():
                if re.match(r"^Examples?:", line):
                    in_example = True
                    continue
                if not in_example:
                    continue
                cmd = line.strip()
                if pending:  # the rest of a line that ended in a backslash
                    cmd = pending + " " + cmd
                    pending = ""
                elif not line.startswith("  ") or not cmd:
                    in_example = False
                    continue
                elif cmd.split()[0] not in tools and not skip_reason(cmd, []):
                    continue
                if cmd.endswith("\\"):
                    pending = cmd[:-1].rstrip()
                    continue
                out.append((" ".join(page) + " --help", cmd))
    return list(dict.fromkeys(out))


def run_help(argv):
    r = subprocess.run(argv, capture_output=True, text=True, timeout=60)
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} exited {r.returncode}: {r.stderr}")
    return r.stdout


def skip_reason(cmd, extra_skips):
    for prefix, reason in SKIPS + extra_skips:
        if cmd.startswith(prefix):
            return reason
    return None


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class RosMaster:
    def __init__(self, work):
        self.port = free_port()
        self.env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{self.port}", ROS_IP="127.0.0.1",
                        ROS_HOME=str(work / "ros_home"), ROS_LOG_DIR=str(work / "ros_home" / "log"))
        self.env.pop("ROS_HOSTNAME", None)
        self.log = open(work / "rosmaster.txt", "w")
        self.proc = subprocess.Popen(["rosmaster", "--core", "-p", str(self.port)], stdout=self.log,
                                     stderr=subprocess.STDOUT, env=self.env)
        deadline = time.time() + MASTER_UP_S
        while time.time() < deadline:
            try:
                socket.create_connection(("127.0.0.1", self.port), timeout=0.5).close()
                return
            except OSError:
                time.sleep(0.2)
        raise SystemExit(f"rosmaster did not come up on port {self.port}")

    def stop(self):
        self.proc.send_signal(signal.SIGINT)
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        self.log.close()


def run_node_line(cmd, work, env, master, log):
    """A ROS node line: up after NODE_UP_S, exit 0 on SIGINT."""
    node_env = dict(env, **{k: master.env[k] for k in ("ROS_MASTER_URI", "ROS_IP", "ROS_HOME", "ROS_LOG_DIR")})
    proc = subprocess.Popen(["bash", "-c", "exec " + cmd], cwd=work, env=node_env, stdout=log, stderr=subprocess.STDOUT)
    time.sleep(NODE_UP_S)
    if proc.poll() is not None:
        return f"exited {proc.returncode} before {NODE_UP_S} s"
    proc.send_signal(signal.SIGINT)
    try:
        rc = proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        return "did not stop within 20 s of SIGINT"
    return None if rc == 0 else f"exited {rc} on SIGINT"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--source", required=True, type=Path)
    ap.add_argument("--build", required=True, type=Path, help="the build tree (its bin/ has the tools)")
    ap.add_argument("--work", required=True, type=Path, help="work dir (replaced)")
    ap.add_argument("--help-skip", action="append", default=[],
                    help="TOOL=REASON: do not run that tool's --help examples (printed with the reason)")
    ap.add_argument("docs", nargs="+", help="Markdown files relative to --source")
    a = ap.parse_args()
    source, build, work = a.source.resolve(), a.build.resolve(), a.work.resolve()
    bin_dir = build / "bin"

    subprocess.run(["rm", "-rf", str(work)], check=True)
    work.mkdir(parents=True)
    for entry in source.iterdir():  # a fresh clone: the tree without build outputs
        if entry.name in ("build", "out", ".git") or entry.name.startswith("build"):
            continue
        (work / entry.name).symlink_to(entry)
    (work / "build").symlink_to(build)  # as after scripts/demo.sh, which builds build/
    # README's PATH line; HOME in the work dir, so that `cmake --install ... --prefix ~/.local`
    # installs there and not into the home of whoever runs the tests.
    (work / "home").mkdir()
    env = dict(os.environ, PATH=f"{bin_dir}:{os.environ['PATH']}", HOME=str(work / "home"))
    tools = {p.name for p in bin_dir.iterdir() if os.access(p, os.X_OK) and p.name.startswith("fusion")}

    failures, ran, skipped = [], 0, 0
    log = open(work / "commands.log", "w")

    def report(status, where, cmd, detail=""):
        print(f"{status:4} {where}: {cmd}" + (f"  -- {detail}" if detail else ""), flush=True)

    # The prelude: the demo, with the tools already built (FUSION_BIN skips setup and build).
    t0 = time.time()
    r = subprocess.run(["scripts/demo.sh"], cwd=work, env=dict(env, FUSION_BIN=str(bin_dir)), stdout=log,
                       stderr=subprocess.STDOUT, timeout=3 * COMMAND_TIMEOUT_S)
    report("ok" if r.returncode == 0 else "FAIL", "prelude", "scripts/demo.sh", f"{time.time() - t0:.0f} s")
    if r.returncode != 0:
        print(f"the demo failed (exit {r.returncode}); see {work / 'commands.log'}")
        return 1

    lines = []
    for doc in a.docs:
        lines += [(f"{doc}:{n}", cmd) for n, cmd in md_commands(source / doc, tools, source)]
    help_skips = dict(s.split("=", 1) for s in a.help_skip)
    for where, cmd in help_commands(bin_dir, tools):
        tool = where.split()[0]
        if tool in help_skips:
            report("skip", where, cmd, help_skips[tool])
            skipped += 1
            continue
        lines.append((where, cmd))

    master = None
    try:
        for where, cmd in lines:
            reason = skip_reason(cmd, [])
            if reason:
                report("skip", where, cmd, reason)
                skipped += 1
                continue
            print(f"\n$ {cmd}", file=log, flush=True)
            t0 = time.time()
            if cmd.split()[0] == "fusion_node":
                master = master or RosMaster(work)
                problem = run_node_line(cmd, work, env, master, log)
            else:
                try:
                    r = subprocess.run(["bash", "-c", cmd], cwd=work, env=env, stdout=log, stderr=subprocess.STDOUT,
                                       timeout=COMMAND_TIMEOUT_S)
                    problem = None if r.returncode == 0 else f"exit {r.returncode}"
                except subprocess.TimeoutExpired:
                    problem = f"timed out after {COMMAND_TIMEOUT_S} s"
            ran += 1
            report("ok" if not problem else "FAIL", where, cmd, problem or f"{time.time() - t0:.1f} s")
            if problem:
                failures.append((where, cmd, problem))
    finally:
        if master:
            master.stop()
        log.close()
    print(f"\n{ran} command lines ran, {len(failures)} failed, {skipped} skipped (each with its reason above); "
          f"output: {work / 'commands.log'}")
    if ran == 0:
        print("no command line found: the parser or the documents are broken")
        return 1
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
