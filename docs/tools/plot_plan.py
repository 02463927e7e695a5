#!/usr/bin/env python3
"""Plots one fine-motion segment of an assembly plan: the recorded palm path,
the low-pass filtered path and the key locations (docs/plan-format.md).

Input: the JSON of `democap plan ID -o plan.json --samples` (the --samples
option adds FineMotion.raw and .filtered). Output: a PNG with x, y, z in the
fine motion's reference frame against session time, the path in 3D, and the
key spacing along the arc length.

Needs Debian's python3-matplotlib (apt-get install python3-matplotlib).

    docs/tools/plot_plan.py plan.json --mate wt_bu --step assemble -o docs/img/plan-fine-motion.png
"""
import argparse
import json
import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

STEPS = {
    "grasp": "PLAN_STEP_GRASP_A",
    "depart": "PLAN_STEP_DEPART_A",
    "assemble": "PLAN_STEP_ASSEMBLE",
    "depart-assembly": "PLAN_STEP_DEPART_ASSEMBLY",
}


def position_mm(sample):
    """Translation of a row-major 4x4 transform, in millimetres."""
    m = sample["T_ref_palm"]["m"]
    return [1000.0 * m[3], 1000.0 * m[7], 1000.0 * m[11]]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("plan", help="plan JSON from democap plan ID -o FILE --samples")
    ap.add_argument("--mate", help="the step's mate (default: the first step)")
    ap.add_argument("--step", choices=sorted(STEPS), default="assemble", help="which fine motion")
    ap.add_argument("-o", "--output", required=True, help="PNG to write")
    args = ap.parse_args()

    with open(args.plan, encoding="utf-8") as f:
        plan = json.load(f)
    steps = plan.get("steps", [])
    step = next((s for s in steps if args.mate in (None, s.get("mate"))), None)
    if step is None:
        sys.exit(f"plot_plan: no step with mate {args.mate!r} in {args.plan}")
    fine = next((m for m in step.get("fine", []) if m.get("step") == STEPS[args.step]), None)
    if fine is None:
        sys.exit(f"plot_plan: step {step.get('mate')} has no {args.step} fine motion")
    raw, filtered, keys = fine.get("raw", []), fine.get("filtered", []), fine.get("keys", [])
    if not raw or not filtered:
        sys.exit("plot_plan: the plan has no raw/filtered samples; extract it with --samples")

    t0 = raw[0].get("t_s", 0.0)
    t_raw = [s.get("t_s", 0.0) - t0 for s in raw]
    t_fil = [s.get("t_s", 0.0) - t0 for s in filtered]
    t_key = [k.get("t_s", 0.0) - t0 for k in keys]
    p_raw = [position_mm(s) for s in raw]
    p_fil = [position_mm(s) for s in filtered]
    p_key = [position_mm(k) for k in keys]
    length_mm = 1000.0 * fine.get("arc_length_m", 0.0)
    frac = [k.get("arc_length_fraction", 0.0) for k in keys]

    fig = plt.figure(figsize=(13, 8.5), dpi=100)
    grid = fig.add_gridspec(3, 2, width_ratios=[1.15, 1], hspace=0.35, wspace=0.22)
    ref = fine.get("reference_part", "?")
    fig.suptitle(
        f"session {plan.get('session_id', '?')} ({plan.get('assembly', '?')}), step {step.get('index', 0)} "
        f"mate {step.get('mate')}: {args.step} fine motion, palm in {ref}'s frame\n"
        f"{len(raw)} frames at 50 Hz; low-pass {plan['settings'].get('cutoff_hz', 0):g} Hz; "
        f"arc length {length_mm:.1f} mm; {len(keys)} key locations",
        fontsize=11,
    )
    for axis, name in enumerate("xyz"):
        ax = fig.add_subplot(grid[axis, 0])
        ax.plot(t_raw, [p[axis] for p in p_raw], ".", color="0.55", ms=4, label="recorded (raw)")
        ax.plot(t_fil, [p[axis] for p in p_fil], "-", color="tab:blue", lw=1.6, label="low-pass filtered")
        ax.plot(t_key, [p[axis] for p in p_key], "o", mfc="none", mec="tab:red", ms=7, mew=1.5,
                label="key locations")
        ax.set_ylabel(f"{name} (mm)")
        ax.grid(alpha=0.3)
        if axis == 0:
            ax.legend(loc="best", fontsize=9)
        if axis == 2:
            ax.set_xlabel("time from the segment's start (s)")

    # The path at equal scale, y (up in democap's frames) vertical.
    ax3 = fig.add_subplot(grid[0:2, 1], projection="3d")

    def xzy(points):
        return [p[0] for p in points], [p[2] for p in points], [p[1] for p in points]

    ax3.plot(*xzy(p_raw), ".", color="0.55", ms=3, label="raw")
    ax3.plot(*xzy(p_fil), "-", color="tab:blue", lw=1.6, label="filtered")
    ax3.plot(*xzy(p_key), "o", mfc="none", mec="tab:red", ms=6, mew=1.3, label="keys")
    ax3.set_xlabel("x (mm)")
    ax3.set_ylabel("z (mm)")
    ax3.set_zlabel("y (mm)")
    ax3.set_title("path, equal scale (y up)", fontsize=10)
    lo = [min(c) for c in xzy(p_raw + p_fil)]
    hi = [max(c) for c in xzy(p_raw + p_fil)]
    half = max(h - l for l, h in zip(lo, hi)) / 2 or 1.0
    for setter, l, h in zip((ax3.set_xlim, ax3.set_ylim, ax3.set_zlim), lo, hi):
        setter((l + h) / 2 - half, (l + h) / 2 + half)
    ax3.set_box_aspect((1, 1, 1))

    axs = fig.add_subplot(grid[2, 1])
    if len(frac) >= 2:
        mid = [100.0 * (a + b) / 2 for a, b in zip(frac, frac[1:])]
        gap = [100.0 * (b - a) for a, b in zip(frac, frac[1:])]
        axs.step(mid, gap, where="mid", color="tab:red")
        axs.plot(mid, gap, "o", color="tab:red", ms=3)
    s = plan["settings"]
    for v, label in ((s.get("max_key_spacing_fraction", 0), "max"), (s.get("min_key_spacing_fraction", 0), "min")):
        axs.axhline(100.0 * v, color="0.4", ls="--", lw=0.8)
        axs.text(101, 100.0 * v, label, va="center", fontsize=8, color="0.3")
    axs.set_xlim(0, 100)
    axs.set_ylim(0, 100.0 * s.get("max_key_spacing_fraction", 0.1) * 1.15)
    axs.set_xlabel("arc length (% of the filtered path)")
    axs.set_ylabel("key spacing (% of L)")
    axs.grid(alpha=0.3)
    if keys:
        kmax = max(k.get("curvature_1_m", 0.0) for k in keys)
        axs.set_title(f"spacing between keys; highest curvature {kmax:.0f} 1/m", fontsize=10)

    fig.savefig(args.output, metadata={"Software": None})
    print(f"wrote {args.output}: step {step.get('mate')} {args.step}, {len(raw)} samples, {len(keys)} keys")


if __name__ == "__main__":
    main()
