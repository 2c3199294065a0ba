#!/usr/bin/env python3
"""Runs a command once, its standard output to /dev/null, and prints "cpu_s wall_s maxrss_kib":
user + system CPU time and peak resident memory from wait4's rusage of the child, wall time from a
monotonic clock. For the benchmark scripts: figures, not assertions.

    bench/measure.py COMMAND [ARGS...]
"""
import os
import sys
import time

start = time.monotonic()
pid = os.fork()
if pid == 0:
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    os.execvp(sys.argv[1], sys.argv[1:])
_, status, usage = os.wait4(pid, 0)
wall = time.monotonic() - start
if status != 0:
    sys.exit("measure: %s failed" % " ".join(sys.argv[1:]))
print("%.4f %.4f %d" % (usage.ru_utime + usage.ru_stime, wall, usage.ru_maxrss))
