#!/usr/bin/env python3
"""Loads a stored capture with the Python client and plots the palm's speed
against session time, with the session's ASSEMBLED events marked
(docs/python.md "Example").

Needs the client on PYTHONPATH (export PYTHONPATH=$PWD/build/clients/python)
and Debian's python3-matplotlib. Without --session it takes the newest
complete session (every mate ASSEMBLED) of --assembly.

    docs/tools/plot_palm_speed.py --server 127.0.0.1:50551 --assembly airplane \
        -o docs/img/palm-speed.png
"""
import argparse
import sys

import matplotlib
import numpy as np

import democap

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def palm_speed(obs, side):
    """Speed of one palm in m/s between consecutive frames where it was seen
    (NaN where it was absent), and the times of those intervals' ends."""
    p, t = obs[f"{side}_palm_pos"], obs["time_s"]
    v = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(t)
    return t[1:], v


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--server", default="127.0.0.1:50551")
    ap.add_argument("--session", help="session id (default: the newest complete one)")
    ap.add_argument("--assembly", default="airplane")
    ap.add_argument("-o", "--output", default="palm-speed.png")
    args = ap.parse_args()

    c = democap.connect(args.server)
    if args.session:
        s = c.session(args.session)
    else:
        found = c.sessions(assembly=args.assembly, complete=True, limit=1)
        if not found:
            sys.exit(f"plot_palm_speed: no complete {args.assembly} session on {args.server}")
        s = found[0]
    obs = c.frames(s.id)
    fig, ax = plt.subplots(figsize=(9, 3.6), dpi=110)
    for side, colour in (("right", "tab:blue"), ("left", "tab:orange")):
        t, v = palm_speed(obs, side)
        if np.isfinite(v).any():
            ax.plot(t, v, color=colour, lw=1, label=f"{side} palm")
    for e in c.events(s.id, kinds=["ASSEMBLED"]):
        x = e.tick * 0.02
        ax.axvline(x, color="tab:green", lw=0.8, ls="--")
        ax.text(x, ax.get_ylim()[1] * 0.95, e.mate, rotation=90, va="top", ha="right",
                fontsize=8, color="tab:green")
    ax.set_xlabel("session time (s)")
    ax.set_ylabel("palm speed (m/s)")
    ax.set_title(f"session {s.id} ({s.assembly}, {len(obs['tick'])} frames, "
                 f"{s.mates_assembled}/{s.mates_total} mates): palm speed, ASSEMBLED dashed")
    ax.legend(loc="upper left")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(args.output)
    print(f"wrote {args.output}: session {s.id}, {len(obs['tick'])} frames")


if __name__ == "__main__":
    main()
