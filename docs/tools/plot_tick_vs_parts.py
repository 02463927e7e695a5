#!/usr/bin/python3
"""Tick cost against the number of parts (docs/benchmarks.md, issue 17 item 3).

    build/tests/bench/bench_scene --benchmark_filter=Kit --benchmark_format=json > kit.json
    /usr/bin/python3 docs/tools/plot_tick_vs_parts.py kit.json docs/img/tick-vs-parts.png

Plots the scene's tick CPU (mean and p99) and the bare Bullet step of the same
world, for the kit awake (its first 100 ticks) and asleep (ticks 150-249).
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(src, out):
    rows = json.load(open(src))["benchmarks"]
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for asleep, style, label in ((0, "-", "awake (first 2 s)"), (1, "--", "asleep")):
        pts = sorted((b["parts"], b) for b in rows if b["asleep"] == asleep)
        n = [p for p, _ in pts]
        ax.plot(n, [b["tick_cpu_mean_ms"] for _, b in pts], "o" + style, label=f"tick mean, {label}")
        ax.plot(n, [b["tick_cpu_p99_ms"] for _, b in pts], "^" + style, label=f"tick p99, {label}")
        ax.plot(n, [b["bare_cpu_mean_ms"] for _, b in pts], "s" + style, label=f"bare Bullet step, {label}")
    ax.axhline(2.0, color="grey", lw=0.8)
    ax.text(6, 2.1, "DESIGN: tick p99 2 ms", color="grey", fontsize=8)
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    ax.set_xticks([6, 12, 24, 48], ["6", "12", "24", "48"])
    ax.set_xlabel("parts (4 cm cubes, no hands)")
    ax.set_ylabel("CPU per 20 ms tick (ms)")
    ax.legend(fontsize=7)
    ax.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
