#!/usr/bin/env python3
"""Checks that `conduit --json` reports are the same, bit for bit, apart from what timing and
the machine's layout change (wall_seconds, mlups, threads, ranks, exchange_seconds_per_step,
phase_seconds, and a run's identity run_id, at any depth).

    python3 scripts/same_report.py [--ranks 1,2,4] one-rank.json two-ranks.json four-ranks.json

Exits 1, listing every difference, where a report differs from the first one. With `--ranks`,
also where a report's rank counts (every `ranks` key, at any depth; at least one) are not the
count given for its file: the reports then come from runs that were decomposed as asked, not
from K copies of a one-rank run. Values are
compared as JSON text, so every float must match to its last digit (conduit writes floats
with round-trip precision).
"""

import json
import sys

VARYING = {
    "wall_seconds",
    "mlups",
    "threads",
    "ranks",
    "exchange_seconds_per_step",
    "phase_seconds",
    "run_id",
}


def differences(a, b, path=""):
    """Every path at which `b` differs from `a`, with both values."""
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            if key in VARYING:
                continue
            if key not in a or key not in b:
                yield f"{path}.{key}: only in {'the first' if key in a else 'this'} report"
                continue
            yield from differences(a[key], b[key], f"{path}.{key}")
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for k, (x, y) in enumerate(zip(a, b)):
            yield from differences(x, y, f"{path}[{k}]")
    elif json.dumps(a) != json.dumps(b):
        yield f"{path or '.'}: {json.dumps(a)} != {json.dumps(b)}"


def rank_counts(value):
    """Every value of a `ranks` key in `value`, at any depth."""
    if isinstance(value, dict):
        for key, item in value.items():
            if key == "ranks":
                yield item
            else:
                yield from rank_counts(item)
    elif isinstance(value, list):
        for item in value:
            yield from rank_counts(item)


def wrong_ranks(report, expected):
    """Why `report` was not run on `expected` ranks (None where it was)."""
    found = list(rank_counts(report))
    if not found or any(count != expected for count in found):
        return f"ranks {found}, expected {expected}"
    return None


def split_ranks(args):
    """The `--ranks A,B,...` option (None without it) and the remaining arguments."""
    if args[:1] != ["--ranks"] or len(args) < 2:
        return None, args
    try:
        return [int(k) for k in args[1].split(",")], args[2:]
    except ValueError:
        sys.exit(f"--ranks = {args[1]}: expected comma-separated rank counts, one per file")


def main(args):
    ranks, paths = split_ranks(args)
    if len(paths) < 2 or (ranks is not None and len(ranks) != len(paths)):
        sys.exit(__doc__)
    reports = []
    for path in paths:
        with open(path, encoding="utf-8") as f:
            reports.append(json.load(f))
    failed = False
    for path, report, count in zip(paths, reports, ranks or []):
        wrong = wrong_ranks(report, count)
        if wrong:
            print(f"{path}: {wrong}")
            failed = True
    for path, report in zip(paths[1:], reports[1:]):
        found = list(differences(reports[0], report))
        for line in found:
            print(f"{path} differs from {paths[0]} at {line}")
        failed |= bool(found)
    if not failed:
        print(f"the same report ({reports[0].get('case')}, passed {reports[0].get('passed')}) in {len(paths)} files")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main(sys.argv[1:])
