#!/usr/bin/env python3
"""Largest difference between two trajectory.csv files with the same columns:
max |a - b| over every numeric field, and the column and time where it is."""
import csv, sys

def rows(path):
    with open(path) as f:
        r = csv.reader(f)
        return next(r), list(r)

(ha, ra), (hb, rb) = rows(sys.argv[1]), rows(sys.argv[2])
if ha != hb or len(ra) != len(rb):
    print(f"shape differs: {len(ha)}x{len(ra)} vs {len(hb)}x{len(rb)}")
    sys.exit(2)
worst = (0.0, "", "")
for a, b in zip(ra, rb):
    for name, x, y in zip(ha, a, b):
        if x == y:
            continue
        if x == "" or y == "":
            print(f"{name} at t={a[0]}: defined in one file only")
            sys.exit(2)
        d = abs(float(x) - float(y))
        if d > worst[0]:
            worst = (d, name, a[0])
print(f"{worst[0]:.3e} (column {worst[1] or '-'}, t = {worst[2] or '-'})")
