#!/usr/bin/env python3
"""Loads a DBC with python3-canmatrix and fails on any warning or error it logs.

Usage: check_dbc_canmatrix.py FILE.dbc [MIN_MESSAGES]
Exit codes: 0 clean, 1 warnings/errors or too few messages, 77 canmatrix not installed (skip).

canmatrix reports problems through `logging` or print() (and keeps going), so every record at
WARNING or above and every line printed while loading counts as a failure. Also cross-checks what canmatrix understood:
every message has a DataID attribute, float32 signals are float, multiplexed messages are.
"""

import io
import logging
import sys


def main() -> int:
    if len(sys.argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    path = sys.argv[1]
    min_messages = int(sys.argv[2]) if len(sys.argv) > 2 else 1

    # Importing canmatrix.formats prints "xls is not supported" etc. for optional back-ends it
    # cannot load; that is not about our file, so import before capturing, quietly.
    saved = sys.stdout, sys.stderr
    sys.stdout, sys.stderr = io.StringIO(), io.StringIO()
    try:
        import canmatrix.formats  # noqa: F401  (Debian: python3-canmatrix)
    except ImportError as exc:
        sys.stdout, sys.stderr = saved
        print(f"canmatrix not available: {exc}")
        return 77
    finally:
        sys.stdout, sys.stderr = saved

    records = []

    class Collect(logging.Handler):
        def emit(self, record):
            records.append(record)

    handler = Collect(level=logging.WARNING)
    root = logging.getLogger()
    root.addHandler(handler)
    root.setLevel(logging.DEBUG)
    # The DBC reader also print()s lines it cannot parse ("error with line no: N") and goes on.
    printed = io.StringIO()
    saved = sys.stdout, sys.stderr
    sys.stdout = sys.stderr = printed
    try:
        dbs = canmatrix.formats.loadp(path)
    except Exception as exc:  # canmatrix raises assorted exceptions on malformed input
        sys.stdout, sys.stderr = saved
        print(f"{path}: canmatrix failed to load: {exc!r}")
        return 1
    finally:
        sys.stdout, sys.stderr = saved
        root.removeHandler(handler)

    problems = [f"{r.levelname}: {r.getMessage()}" for r in records]
    problems += [f"printed: {line}" for line in printed.getvalue().splitlines() if line.strip()]
    if not dbs:
        problems.append("no database loaded")
    for db in dbs.values():
        if len(db.frames) < min_messages:
            problems.append(f"only {len(db.frames)} messages (expected at least {min_messages})")
        for frame in db.frames:
            if "DataID" not in frame.attributes:
                problems.append(f"{frame.name}: no DataID attribute")
            if not frame.comment:
                problems.append(f"{frame.name}: no comment")
            for sig in frame.signals:
                if not sig.comment:
                    problems.append(f"{frame.name}.{sig.name}: no comment")
            if frame.name.startswith("CALIB_PARAMS"):
                floats = [s for s in frame.signals if s.is_float]
                if len(floats) < 7:
                    problems.append(f"{frame.name}: {len(floats)} float signals, expected 7")
                if not frame.is_multiplexed:
                    problems.append(f"{frame.name}: not multiplexed")

    if problems:
        print(f"{path}: {len(problems)} problem(s) under canmatrix:")
        for p in problems:
            print("  " + p)
        return 1
    total = sum(len(db.frames) for db in dbs.values())
    print(f"{path}: loaded {total} messages, no warnings")
    return 0


if __name__ == "__main__":
    sys.exit(main())
