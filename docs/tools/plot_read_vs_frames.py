#!/usr/bin/python3
"""Storage read time against session length (docs/benchmarks.md, issue 17 item 3).

    build/tests/bench/bench_storage --benchmark_filter='BM_ReadSession(Pg)?/' \\
        --benchmark_out=read.json --benchmark_out_format=json
    /usr/bin/python3 docs/tools/plot_read_vs_frames.py read.json docs/img/read-vs-frames.png

Plots the wall time to read a whole stored session (2 KB frames) of N frames,
SQLite and, if present, PostgreSQL, with DESIGN's budget (30,000 frames in
0.5 s) marked, and prints a Markdown table of the points.
"""
import json
import re
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

UNIT_MS = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}


def points(rows, name):
    out = []
    for b in rows:
        m = re.fullmatch(name + r"/(\d+)(/real_time)?", b["name"])
        if not m or b.get("run_type", "iteration") != "iteration":
            continue
        out.append((int(m.group(1)), b["real_time"] * UNIT_MS[b["time_unit"]]))
    return sorted(out)


def main(src, out):
    rows = json.load(open(src))["benchmarks"]
    series = [("SQLite", points(rows, "BM_ReadSession")), ("PostgreSQL", points(rows, "BM_ReadSessionPg"))]
    fig, ax = plt.subplots(figsize=(7, 4.2))
    print("| frames | " + " | ".join(f"{n} read | {n} µs/frame" for n, p in series if p) + " |")
    print("|---" * (1 + 2 * sum(1 for _, p in series if p)) + "|")
    frames = sorted({f for _, p in series for f, _ in p})
    for f in frames:
        cells = []
        for _, p in series:
            if not p:
                continue
            ms = dict(p).get(f)
            cells += [f"{ms:.1f} ms", f"{1000 * ms / f:.2f}"] if ms is not None else ["", ""]
        print(f"| {f:,} | " + " | ".join(cells) + " |")
    for (name, p), marker in zip(series, ("o-", "s-")):
        if p:
            ax.plot([f for f, _ in p], [ms for _, ms in p], marker, label=name)
    ax.plot([30000], [500], "k*", ms=10, label="DESIGN: 30,000 frames in 0.5 s")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("frames in the session (2 KB each)")
    ax.set_ylabel("read the whole session (ms, wall)")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
