#!/usr/bin/env python3
"""Thins a discharge curve (t_s,discharged) to the rows that carry it: the first and the
last, and the row on each side of every change of the count. Read as a step function
(held until the next row), the thinned curve is the same curve.

    scripts/peer/thin_discharge.py IN.csv OUT.csv
"""
import csv
import sys


def main() -> int:
    if len(sys.argv) != 3:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    with open(sys.argv[1], newline="") as f:
        rows = list(csv.reader(f))
    if not rows or rows[0] != ["t_s", "discharged"]:
        print(f"{sys.argv[1]}: line 1: header must be t_s,discharged", file=sys.stderr)
        return 1
    body = rows[1:]
    keep = []
    for i, r in enumerate(body):
        first_or_last = i == 0 or i == len(body) - 1
        changes = (i > 0 and body[i - 1][1] != r[1]) or (
            i + 1 < len(body) and body[i + 1][1] != r[1]
        )
        if first_or_last or changes:
            keep.append(r)
    with open(sys.argv[2], "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["t_s", "discharged"])
        w.writerows(keep)
    return 0


if __name__ == "__main__":
    sys.exit(main())
