#!/usr/bin/python3
"""Tick cost and server memory against concurrent physics sessions, in one run
(docs/benchmarks.md "Tick cost against concurrent sessions", issue 17 item 3).

    /usr/bin/python3 tests/bench/sessions_curve.py [--build build] [--points 1,2,4,8,16,32]
        [--db CAPTURE.db --id N] [--out sessions.json] [--png docs/img/tick-vs-sessions.png]
        [--rss-png docs/img/rss-vs-sessions.png] [--server-cpus 0] [--tick-threads 2]

Without --db it first makes one airplane capture (a democap-server on a fresh
SQLite file, `democap record --assembly airplane --source synthetic:airplane`,
about 65 s). Then for each point N: a fresh democap-server (its own SQLite
file, `--tick-budget 0 --max-sessions 0` so that admission refuses none of the
N; optionally pinned with taskset), `democap-loadgen --replay CAPTURE --ids N
--sessions N --server ADDR --server-pid PID --json ...`, the server's RSS
sampled every 0.2 s for its peak, `democap server status --json` after the
replay, the server stopped. The denominator is `bench_capture_tick CAPTURE ID`:
the same capture's ticks through a fresh scene in one thread, no server around
it (thread CPU per tick). Writes every figure to --out, prints a Markdown
table and, with --png/--rss-png, plots (docs/tools/plot_tick_vs_sessions.py).
Each point takes the capture's length (~63 s for a speed-1 airplane) plus
~5 s; 1..32 with a new capture: about 8 minutes.
"""
import argparse
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

SRC = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rss_bytes(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


class Server:
    """A democap-server on a fresh port and database, stopped with SIGTERM."""

    def __init__(self, args, db, log, extra=()):
        self.port = free_port()
        self.address = f"127.0.0.1:{self.port}"
        cmd = [
            os.path.join(args.build, "server/rpc/democap-server"),
            "--listen", self.address, "--db", db,
            "--catalog", os.path.join(SRC, "server/catalog"), "--workcells", "",
            "--tick-threads", str(args.tick_threads), "--log-level", "warn", *extra,
        ]
        if args.server_cpus:
            cmd = ["taskset", "-c", args.server_cpus] + cmd
        self.log = open(log, "w")
        self.proc = subprocess.Popen(cmd, stdout=self.log, stderr=subprocess.STDOUT)
        self.cli = os.path.join(args.build, "clients/cli/democap")
        for _ in range(300):  # the catalog's colliders load first
            if self.proc.poll() is not None:
                sys.exit(f"democap-server exited {self.proc.returncode}: see {log}")
            if self.status() is not None:
                return
            time.sleep(0.2)
        sys.exit(f"democap-server on {self.address} did not answer in 60 s: see {log}")

    def status(self):
        r = subprocess.run([self.cli, "server", "status", "--json", "--server", self.address],
                           capture_output=True, text=True)
        return json.loads(r.stdout) if r.returncode == 0 else None

    def stop(self):
        self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.log.close()


def make_capture(args, work):
    db = os.path.join(work, "capture.db")
    server = Server(args, db, os.path.join(work, "capture-server.log"))
    t0 = time.time()
    r = subprocess.run([server.cli, "record", "--assembly", "airplane", "--source",
                        "synthetic:airplane", "--server", server.address],
                       capture_output=True, text=True)
    server.stop()
    if r.returncode != 0:
        sys.exit(f"democap record failed ({r.returncode}): {r.stderr.strip()}")
    sid = int(r.stdout.strip().splitlines()[-1])
    print(f"capture: session {sid} of {db} in {time.time() - t0:.0f} s", flush=True)
    return db, sid


def denominator(args, db, sid):
    exe = os.path.join(args.build, "tests/bench/bench_capture_tick")
    r = subprocess.run([exe, db, str(sid), "--catalog", os.path.join(SRC, "server/catalog")],
                       capture_output=True, text=True)
    m = re.search(r"(\d+) ticks, run 1: tick CPU p50 ([\d.]+) p99 ([\d.]+) max ([\d.]+) "
                  r"mean ([\d.]+) ms.*state hashes (.*)$", r.stdout, re.M)
    if r.returncode != 0 or not m:
        sys.exit(f"bench_capture_tick failed: {r.stdout}{r.stderr}")
    return {"command": f"bench_capture_tick CAPTURE {sid}", "ticks": int(m.group(1)),
            "tick_cpu_p50_ms": float(m.group(2)), "tick_cpu_p99_ms": float(m.group(3)),
            "tick_cpu_max_ms": float(m.group(4)), "tick_cpu_mean_ms": float(m.group(5)),
            "state_hashes": m.group(6).strip()}


def bullet_share(args, work, db, sid):
    """Instructions of the bare Bullet step (SceneWorld::Step, every substep) among those of
    the whole scene tick (TimedStep) of the same capture: callgrind, so load-independent."""
    exe = os.path.join(args.build, "tests/bench/bench_capture_tick")
    out = os.path.join(work, "callgrind.out")
    subprocess.run(["valgrind", "--tool=callgrind", "--toggle-collect=*TimedStep*",
                    f"--callgrind-out-file={out}", exe, db, str(sid), "--catalog",
                    os.path.join(SRC, "server/catalog")], check=True, capture_output=True)
    r = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100", out],
                       capture_output=True, text=True, check=True)

    def ir(pattern):
        for line in r.stdout.splitlines():
            if re.search(pattern, line):
                return int(line.split()[0].replace(",", ""))
        return 0

    total, world = ir(r"\bTimedStep\("), ir(r"SceneWorld::Step\(")
    return {"command": "valgrind --tool=callgrind --toggle-collect='*TimedStep*' "
                       f"bench_capture_tick CAPTURE {sid}",
            "tick_instructions": total, "world_step_instructions": world,
            "world_step_share": world / total if total else 0}


def run_point(args, work, db, sid, n):
    sdb = os.path.join(work, f"point-{n}.db")
    server = Server(args, sdb, os.path.join(work, f"point-{n}-server.log"),
                    ("--tick-budget", "0", "--max-sessions", "0"))
    idle_rss = rss_bytes(server.proc.pid)
    peak = [idle_rss]
    done = threading.Event()

    def sample():
        while not done.is_set():
            peak[0] = max(peak[0], rss_bytes(server.proc.pid))
            time.sleep(0.2)

    sampler = threading.Thread(target=sample)
    sampler.start()
    out = os.path.join(work, f"point-{n}.json")
    t0 = time.time()
    r = subprocess.run([os.path.join(args.build, "tests/bench/democap-loadgen"), "--replay", db,
                        "--ids", str(sid), "--sessions", str(n), "--server", server.address,
                        "--server-pid", str(server.proc.pid), "--json", out,
                        "--stagger-ms", str(args.stagger_ms)],
                       capture_output=True, text=True)
    wall = time.time() - t0
    status = server.status()
    done.set()
    sampler.join()
    server.stop()
    if r.returncode not in (0, 3) or not os.path.exists(out):
        sys.exit(f"democap-loadgen ({n} sessions) exited {r.returncode}: {r.stderr.strip()}")
    point = json.load(open(out))
    point.update({"wall_s": wall, "rss_idle_bytes": idle_rss, "rss_peak_bytes": peak[0],
                  "loadavg_after": os.getloadavg()[0], "loadgen_exit": r.returncode,
                  "server_status": status})
    return point


def table(result):
    d = result["denominator"]
    print(f"\ndenominator: {d['command']}: tick CPU p50 {d['tick_cpu_p50_ms']:.3f} "
          f"p99 {d['tick_cpu_p99_ms']:.3f} mean {d['tick_cpu_mean_ms']:.3f} ms ({d['state_hashes']})")
    if "bullet" in result:
        share = result["bullet"]["world_step_share"]
        print(f"bare Bullet step (SceneWorld::Step): {share:.1%} of the tick's instructions: "
              f"~{share * d['tick_cpu_mean_ms']:.3f} ms of the {d['tick_cpu_mean_ms']:.3f} ms mean")
    print("| sessions | same as original | tick compute p50 (median) | p99 (median / worst) | "
          "p99 / bench p99 | late | rebased | sample → viewer p99 | server CPU per tick | "
          "tick threads CPU per tick | RSS peak | RSS per session | load avg |")
    print("|---" * 13 + "|")
    for p in result["points"]:
        n = p["sessions"]
        print(f"| {n} | {p['same']} of {n} | {p['median_tick_p50_ms']:.2f} ms | "
              f"{p['median_tick_p99_ms']:.2f} / {p['worst_tick_p99_ms']:.2f} ms | "
              f"{p['median_tick_p99_ms'] / d['tick_cpu_p99_ms']:.2f} | "
              f"{p['late']} of {p['ticks']} ({100 * p['late'] / max(1, p['ticks']):.2f} %) | "
              f"{p['rebased']} | {p['sample_viewer_p99_ms']:.1f} ms | "
              f"{p['server_cpu_ms_per_tick']:.2f} ms | {p['tick_thread_cpu_ms_per_tick']:.2f} ms | "
              f"{p['rss_peak_bytes'] / 1e6:.0f} MB | "
              f"{(p['rss_during_bytes'] - p['rss_before_bytes']) / 1e6 / n:.1f} MB | "
              f"{p['loadavg_after']:.1f} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", default=os.path.join(SRC, "build"))
    ap.add_argument("--points", default="1,2,4,8,16,32")
    ap.add_argument("--db", help="a SQLite file holding the capture to replay (else one is made)")
    ap.add_argument("--id", type=int, help="with --db: the capture's session id")
    ap.add_argument("--out", default="sessions.json")
    ap.add_argument("--png", help="tick cost plot (docs/img/tick-vs-sessions.png)")
    ap.add_argument("--rss-png", help="RSS plot (docs/img/rss-vs-sessions.png)")
    ap.add_argument("--server-cpus", default="", help="taskset -c LIST for the server")
    ap.add_argument("--tick-threads", type=int, default=2)
    ap.add_argument("--stagger-ms", type=float, default=0,
                    help="democap-loadgen --stagger-ms: pause between creating two sessions")
    ap.add_argument("--keep", action="store_true", help="keep the work folder (logs, databases)")
    ap.add_argument("--callgrind", action="store_true",
                    help="also count the bare Bullet step's share of the tick's instructions "
                         "(valgrind; ~5 min more)")
    args = ap.parse_args()
    if bool(args.db) != bool(args.id):
        ap.error("--db and --id go together")
    points = [int(x) for x in args.points.split(",")]
    work = tempfile.mkdtemp(prefix="democap-sessions-curve-")
    try:
        db, sid = (os.path.abspath(args.db), args.id) if args.db else make_capture(args, work)
        result = {"capture": {"db": db if args.db else "(made by this run)", "session": sid},
                  "started_utc": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime()),
                  "loadavg_before": os.getloadavg()[0], "server_cpus": args.server_cpus,
                  "tick_threads": args.tick_threads, "stagger_ms": args.stagger_ms,
                  "denominator": denominator(args, db, sid), "points": []}
        if args.callgrind:
            result["bullet"] = bullet_share(args, work, db, sid)
            b = result["bullet"]
            print(f"bare Bullet step: {b['world_step_share']:.1%} of the tick's instructions "
                  f"({b['world_step_instructions']:,} of {b['tick_instructions']:,})", flush=True)
        for n in points:
            p = run_point(args, work, db, sid, n)
            result["points"].append(p)
            print(f"{n} sessions: {p['same']} same, late {p['late']} of {p['ticks']}, rebased "
                  f"{p['rebased']}, tick p99 (median) {p['median_tick_p99_ms']:.2f} ms, "
                  f"{p['wall_s']:.0f} s, load {p['loadavg_after']:.1f}", flush=True)
            json.dump(result, open(args.out, "w"), indent=1)
        table(result)
        plot = os.path.join(SRC, "docs/tools/plot_tick_vs_sessions.py")
        if args.png or args.rss_png:
            subprocess.run([sys.executable, plot, args.out, args.png or "", args.rss_png or ""],
                           check=True)
    finally:
        if args.keep:
            print(f"work folder: {work}")
        else:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
