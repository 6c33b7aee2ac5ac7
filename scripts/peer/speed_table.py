#!/usr/bin/env python3
"""Write the speed.md table of scripts/peer/speed_compare.sh (Python 3 stdlib only).

Usage: speed_table.py OUT.md --liggghts WALL_S LOG [LOG ...] --vibrotwin LABEL WALL_S SUMMARY_JSON
       [--vibrotwin ...] [--machine TEXT] [--note TEXT]

LIGGGHTS steps are the sum of the "Loop time of T on P procs for N steps" lines of its logs;
vibrotwin steps come from its summary.json ("steps"). Wall seconds are whole processes
(start-up, generation and vibration, output), measured by the calling script.
"""
import argparse
import json
import re
import sys

LOOP = re.compile(r"^Loop time of (\S+) on (\d+) procs for (\d+) steps")


def die(msg):
    sys.exit(f"speed_table.py: error: {msg}")


def liggghts_steps(logs):
    steps, loop_s = 0, 0.0
    for path in logs:
        try:
            lines = [l for l in open(path, errors="replace") if LOOP.match(l)]
        except OSError as e:
            die(f"cannot read {path}: {e.strerror}")
        if not lines:
            die(f"no 'Loop time of ...' line in {path} (did LIGGGHTS finish?)")
        for l in lines:
            m = LOOP.match(l)
            loop_s += float(m.group(1))
            steps += int(m.group(3))
    return steps, loop_s


def vt_steps(path):
    try:
        s = json.load(open(path))
    except OSError as e:
        die(f"cannot read {path}: {e.strerror}")
    except json.JSONDecodeError as e:
        die(f"{path} is not JSON: {e}")
    if "steps" not in s:
        die(f"no 'steps' in {path}")
    return int(s["steps"]), s.get("wall_s"), int(s.get("crowded_steps") or 0)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--liggghts", nargs="+", required=True, metavar="WALL_S LOG")
    ap.add_argument("--vibrotwin", nargs=3, action="append", required=True,
                    metavar=("LABEL", "WALL_S", "SUMMARY_JSON"))
    ap.add_argument("--machine", default="")
    ap.add_argument("--note", action="append", default=[])
    a = ap.parse_args()
    if len(a.liggghts) < 2:
        die("--liggghts needs WALL_S and at least one log")

    lg_wall = float(a.liggghts[0])
    lg_steps, lg_loop = liggghts_steps(a.liggghts[1:])
    lg_us = lg_wall * 1e6 / lg_steps
    rows = [("LIGGGHTS 3.8.0 (1 process)", lg_wall, lg_steps, lg_us, f"{lg_loop:.1f}", "")]
    crowded = []
    for label, wall, summ in a.vibrotwin:
        wall = float(wall)
        steps, inner, n_crowded = vt_steps(summ)
        if n_crowded:
            crowded.append(f"{label}: {n_crowded} of {steps} steps on one thread "
                           "(the engine found its workers often not running; summary.json "
                           "crowded_steps).")
        us = wall * 1e6 / steps
        inner_s = f"{inner:.1f}" if isinstance(inner, (int, float)) else "n/a"
        rows.append((label, wall, steps, us, inner_s, f"{lg_us / us:.2f}"))

    with open(a.out, "w") as f:
        f.write("# LIGGGHTS vs vibrotwin, same case, same machine, one run\n\n")
        if a.machine:
            f.write(a.machine.rstrip() + "\n\n")
        f.write("| program | wall s (whole process) | steps | us/step (wall / steps) "
                "| inner s (Loop time / summary wall_s) | LIGGGHTS/vibrotwin (us/step) |\n")
        f.write("|---|---:|---:|---:|---:|---:|\n")
        for label, wall, steps, us, inner, ratio in rows:
            f.write(f"| {label} | {wall:.2f} | {steps} | {us:.2f} | {inner} | {ratio or '-'} |\n")
        for n in a.note + crowded:
            f.write(f"\n{n}\n")
    sys.stdout.write(open(a.out).read())


if __name__ == "__main__":
    main()
