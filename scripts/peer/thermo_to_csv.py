#!/usr/bin/env python3
"""Convert a LIGGGHTS thermo table (from a screen log) into t_s,discharged CSV.

Usage: thermo_to_csv.py LOG OUT.csv [--n N] [--run K] [--column NAME]

A thermo table starts at a header line whose first word is "Step" and ends at the
"Loop time of ..." line. Lines inside it that are not rows of numbers with the header's
field count (WARNING:, INFO:, insertion messages, ...) are skipped. --run K picks the K-th
table (1-based, default 2: in.mini's vibration stage; negative counts from the end).
discharged = N - left, where "left" is the --column value (default: v_left / left if the
table has it, else Atoms). Python 3 stdlib only.
"""
import argparse
import math
import sys


def die(msg):
    sys.exit(f"thermo_to_csv.py: error: {msg}")


def is_number(tok):
    try:
        float(tok)
        return True
    except ValueError:
        return False


def read_tables(path):
    """Return a list of (header, rows, loop_line) for each thermo table in the log."""
    tables = []
    header, rows = None, None
    with open(path, errors="replace") as f:
        for line in f:
            words = line.split()
            if not words:
                continue
            if words[0].lower() == "step" and len(words) >= 2 and not is_number(words[1]):
                if header is not None:  # a table without its Loop time line (e.g. crashed run)
                    tables.append((header, rows, None))
                header, rows = words, []
                continue
            if header is None:
                continue
            if line.startswith("Loop time"):
                tables.append((header, rows, line.strip()))
                header, rows = None, None
                continue
            if len(words) == len(header) and all(is_number(w) for w in words):
                rows.append([float(w) for w in words])
    if header is not None:
        tables.append((header, rows, None))
    return tables


def pick_column(header, wanted):
    lower = [h.lower() for h in header]
    names = [wanted] if wanted else ["v_left", "left", "atoms"]
    for name in names:
        if name.lower() in lower:
            return lower.index(name.lower())
    die(f"no column {' / '.join(names)} in the thermo header: {' '.join(header)}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("log")
    ap.add_argument("out")
    ap.add_argument("--n", type=int, default=300, help="beads inserted (default 300)")
    ap.add_argument("--run", type=int, default=2, help="which thermo table, 1-based (default 2)")
    ap.add_argument("--column", default=None, help="beads-left column (default v_left/left/atoms)")
    a = ap.parse_args()

    try:
        tables = read_tables(a.log)
    except OSError as e:
        die(f"cannot read {a.log}: {e.strerror}")
    if not tables:
        die(f"no thermo table (a 'Step ...' header line) found in {a.log}")
    try:
        header, rows, loop = tables[a.run - 1 if a.run > 0 else a.run]
    except IndexError:
        die(f"asked for thermo table {a.run} but {a.log} has only {len(tables)}")
    if not rows:
        die(f"thermo table {a.run} in {a.log} has a header but no numeric rows")
    if loop is None:
        print(f"thermo_to_csv.py: warning: table {a.run} has no 'Loop time' line "
              "(the run did not finish?)", file=sys.stderr)
    lower = [h.lower() for h in header]
    if "time" not in lower:
        die(f"no Time column in the thermo header: {' '.join(header)}")
    it = lower.index("time")
    il = pick_column(header, a.column)
    if abs(rows[0][it]) > 1e-9:
        print(f"thermo_to_csv.py: warning: the table starts at time {rows[0][it]:g}, not 0",
              file=sys.stderr)
    with open(a.out, "w") as f:
        f.write("t_s,discharged\n")
        for r in rows:
            left = r[il]
            if math.isnan(left):
                continue
            f.write(f"{r[it]:.6f},{a.n - int(round(left))}\n")
    last = rows[-1]
    print(f"{a.out}: {len(rows)} rows from thermo table {a.run} of {len(tables)} "
          f"(column {header[il]}), t = {rows[0][it]:g}..{last[it]:g} s, "
          f"discharged at end {a.n - int(round(last[il]))} of {a.n}")


if __name__ == "__main__":
    main()
