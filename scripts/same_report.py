#!/usr/bin/env python3
"""Checks that `conduit --json` reports are the same, bit for bit, apart from what timing and
the machine's layout change (wall_seconds, mlups, threads, ranks, exchange_seconds_per_step,
phase_seconds, and a run's identity run_id, at any depth).

    python3 scripts/same_report.py one-rank.json two-ranks.json four-ranks.json

Exits 1, listing every difference, where a report differs from the first one. Values are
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


def main(paths):
    if len(paths) < 2:
        sys.exit(__doc__)
    reports = []
    for path in paths:
        with open(path, encoding="utf-8") as f:
            reports.append(json.load(f))
    failed = False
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
