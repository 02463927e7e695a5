#!/usr/bin/python3
"""Tick cost and server RSS against concurrent airplane sessions
(docs/benchmarks.md, issue 17 item 3), from tests/bench/sessions_curve.py's JSON.

    /usr/bin/python3 docs/tools/plot_tick_vs_sessions.py sessions.json \\
        docs/img/tick-vs-sessions.png docs/img/rss-vs-sessions.png

The first plot: the live server's tick compute p50 and p99 (median over the
sessions of a point, and the worst session's p99), its CPU per tick (whole
process, and the tick threads alone), against the denominator: the same
capture's tick in bench_capture_tick (no server; thread CPU). Late ticks in %
on the right axis. The second: the server's RSS (peak, and per session). An
empty file name skips that plot.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(src, tick_png, rss_png):
    r = json.load(open(src))
    pts = sorted(r["points"], key=lambda p: p["sessions"])
    n = [p["sessions"] for p in pts]
    d = r["denominator"]
    if tick_png:
        fig, ax = plt.subplots(figsize=(7.5, 4.5))
        ax.plot(n, [p["median_tick_p50_ms"] for p in pts], "o-", label="tick compute p50 (median session)")
        ax.plot(n, [p["median_tick_p99_ms"] for p in pts], "^-", label="tick compute p99 (median session)")
        ax.plot(n, [p["worst_tick_p99_ms"] for p in pts], "v:", label="tick compute p99 (worst session)")
        ax.plot(n, [p["server_cpu_ms_per_tick"] for p in pts], "s--", label="server process CPU per tick")
        ax.plot(n, [p["tick_thread_cpu_ms_per_tick"] for p in pts], "d--", label="tick threads' CPU per tick")
        ax.axhline(d["tick_cpu_p99_ms"], color="k", lw=0.8, ls="-.")
        ax.axhline(d["tick_cpu_p50_ms"], color="k", lw=0.8, ls=":")
        ax.text(n[0], d["tick_cpu_p99_ms"] * 1.05, "bench_capture_tick p99 (no server)", fontsize=7)
        ax.text(n[0], d["tick_cpu_p50_ms"] * 1.05, "bench_capture_tick p50", fontsize=7)
        ax.axhline(2.0, color="grey", lw=0.8)
        ax.text(n[-1], 2.1, "DESIGN: p99 2 ms", color="grey", fontsize=7, ha="right")
        ax.set_xscale("log", base=2)
        ax.set_xticks(n, [str(x) for x in n])
        ax.set_yscale("log")
        ax.set_xlabel("concurrent airplane sessions (replays of one capture)")
        ax.set_ylabel("ms per 20 ms tick")
        ax2 = ax.twinx()
        ax2.bar(n, [100 * p["late"] / max(1, p["ticks"]) for p in pts], width=[x * 0.25 for x in n],
                color="tab:red", alpha=0.25, label="late ticks (%)")
        ax2.set_ylabel("late ticks (%)", color="tab:red")
        ax2.set_ylim(bottom=0)
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        ax.legend(h1 + h2, l1 + l2, fontsize=7, loc="upper left")
        ax.grid(True, which="both", lw=0.3)
        fig.tight_layout()
        fig.savefig(tick_png, dpi=110)
    if rss_png:
        fig, ax = plt.subplots(figsize=(7, 4.2))
        ax.plot(n, [p["rss_peak_bytes"] / 1e6 for p in pts], "o-", label="server RSS, peak during the replay")
        ax.plot(n, [p["rss_idle_bytes"] / 1e6 for p in pts], "k:", label="server RSS before the sessions")
        ax.set_xscale("log", base=2)
        ax.set_xticks(n, [str(x) for x in n])
        ax.set_xlabel("concurrent airplane sessions")
        ax.set_ylabel("MB")
        ax2 = ax.twinx()
        ax2.plot(n, [(p["rss_during_bytes"] - p["rss_before_bytes"]) / 1e6 / p["sessions"] for p in pts],
                 "s--", color="tab:green", label="per session (MB)")
        ax2.set_ylabel("MB per session", color="tab:green")
        ax2.set_ylim(bottom=0)
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        ax.legend(h1 + h2, l1 + l2, fontsize=7, loc="upper left")
        ax.grid(True, which="both", lw=0.3)
        fig.tight_layout()
        fig.savefig(rss_png, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else "", sys.argv[3] if len(sys.argv) > 3 else "")
