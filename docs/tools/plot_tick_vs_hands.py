#!/usr/bin/python3
"""Tick cost against the number of tracked hands (docs/benchmarks.md, issue 17 item 3).

    build/tests/bench/bench_scene --benchmark_filter=HandsTick --benchmark_format=json > hands.json
    /usr/bin/python3 docs/tools/plot_tick_vs_hands.py hands.json docs/img/tick-vs-hands.png

Plots the scene's tick CPU (mean and p99) and the bare Bullet step of the same
world for 0, 1 and 2 open hands hovering over an asleep 12-cube kit.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(src, out):
    rows = sorted((b for b in json.load(open(src))["benchmarks"] if "hands" in b), key=lambda b: b["hands"])
    n = [int(b["hands"]) for b in rows]
    fig, ax = plt.subplots(figsize=(6, 3.8))
    ax.plot(n, [b["tick_cpu_mean_ms"] for b in rows], "o-", label="tick mean")
    ax.plot(n, [b["tick_cpu_p99_ms"] for b in rows], "^-", label="tick p99")
    ax.plot(n, [b["bare_cpu_mean_ms"] for b in rows], "s--", label="bare Bullet step, mean")
    ax.set_xticks([0, 1, 2])
    ax.set_ylim(bottom=0)
    ax.set_xlabel("tracked hands (open, hovering over 12 asleep cubes)")
    ax.set_ylabel("CPU per 20 ms tick (ms)")
    ax.legend(fontsize=8)
    ax.grid(True, lw=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
