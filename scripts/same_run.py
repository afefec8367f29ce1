#!/usr/bin/env python3
"""Checks that `conduit run --out DIR` folders hold the same run, bit for bit: the CSVs
(trajectories, collisions, forces) and every field file byte for byte, and summary.json apart
from what timing and the machine's layout change (as scripts/same_report.py compares reports).

    python3 scripts/same_run.py [--ranks 1,2,4] one-rank/ two-ranks/ four-ranks/

Exits 1, listing every difference, where a folder differs from the first one; with `--ranks`,
also where a summary's rank counts are not the count given for its folder (same_report.py).
"""

import json
import os
import sys

from same_report import differences, split_ranks, wrong_ranks

FILES = ["trajectories.csv", "collisions.csv", "forces.csv"]


def outputs(folder):
    """The files compared byte for byte, relative to `folder`."""
    names = [name for name in FILES if os.path.exists(os.path.join(folder, name))]
    fields = os.path.join(folder, "fields")
    if os.path.isdir(fields):
        names += sorted(os.path.join("fields", n) for n in os.listdir(fields))
    return names


def read(path):
    with open(path, "rb") as f:
        return f.read()


def summary(folder):
    with open(os.path.join(folder, "summary.json"), encoding="utf-8") as f:
        return json.load(f)


def main(args):
    ranks, folders = split_ranks(args)
    if len(folders) < 2 or (ranks is not None and len(ranks) != len(folders)):
        sys.exit(__doc__)
    first = folders[0]
    expected = outputs(first)
    if not expected:
        sys.exit(f"{first}: no run outputs")
    failed = False
    for folder, count in zip(folders, ranks or []):
        wrong = wrong_ranks(summary(folder), count)
        if wrong:
            print(f"{folder}/summary.json: {wrong}")
            failed = True
    for folder in folders[1:]:
        found = outputs(folder)
        if found != expected:
            print(f"{folder} holds {found}, {first} holds {expected}")
            failed = True
            continue
        for name in expected:
            if read(os.path.join(first, name)) != read(os.path.join(folder, name)):
                print(f"{folder}/{name} differs from {first}/{name}")
                failed = True
        for line in differences(summary(first), summary(folder)):
            print(f"{folder}/summary.json differs from {first}/summary.json at {line}")
            failed = True
    if not failed:
        print(f"the same run ({len(expected)} output files and the summary) in {len(folders)} folders")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main(sys.argv[1:])
