#!/usr/bin/python3
"""The Python package's figures, same run (docs/performance.md, section 7). Figures, not assertions.

  decode   Database.decode_log of an N-frame log (SENSOR_RAW at 1 kHz, `anglegw simulate`) into
           numpy columns, against canmatrix (Debian 0.9.5) decoding frame by frame in a Python loop
           (on a SAMPLE of the frames, per-frame time reported and scaled), and against the C++
           `anglegw dbc decode anglegw.dbc in.log` (JSON lines to /dev/null) and its CSV form.
  batch    anglegw.batch over 16 bench logs: the serial loop, then a LocalCluster of 1 and of 2
           worker processes (loopback, no dashboard); wall times and the overhead per log.

  bench/python_bench.py [BUILD_DIR (build/ci)] [FRAMES (1000000)] [ROUNDS (3)] [SAMPLE (20000)]

Times: CPU (user + system) and wall of the median round; decode_log's CPU time is this process's.
"""

import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
build = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else os.path.join(here, "build", "ci"))
frames = int(sys.argv[2]) if len(sys.argv) > 2 else 1_000_000
rounds = int(sys.argv[3]) if len(sys.argv) > 3 else 3
sample = int(sys.argv[4]) if len(sys.argv) > 4 else 20_000
sys.path.insert(0, os.path.join(build, "python"))
os.environ["PYTHONPATH"] = os.path.join(build, "python")
anglegw_cli = os.path.join(build, "bin", "anglegw")
shipped_dbc = os.path.join(here, "dbc", "anglegw.dbc")

import numpy as np  # noqa: E402

import anglegw  # noqa: E402
from anglegw import batch  # noqa: E402


def cpu_self():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def timed(fn):
    """(cpu_s, wall_s) of fn() in this process."""
    c, w = cpu_self(), time.monotonic()
    fn()
    return cpu_self() - c, time.monotonic() - w


def timed_command(args):
    """(cpu_s, wall_s) of a child process, its output to /dev/null."""
    w = time.monotonic()
    with open(os.devnull, "w") as null:
        child = subprocess.Popen(args, stdout=null)
        _, status, usage = os.wait4(child.pid, 0)
    if status != 0:
        sys.exit(f"python_bench: {' '.join(args)} failed")
    return usage.ru_utime + usage.ru_stime, time.monotonic() - w


def median(runs):
    return statistics.median(c for c, _ in runs), statistics.median(w for _, w in runs)


def canmatrix_per_frame(log, count):
    import canmatrix.formats
    cm = next(iter(canmatrix.formats.loadp(shipped_dbc).values()))
    f = anglegw.read_log(log)
    payloads = [f.payload(i) for i in range(count)]
    ids = f.id[:count].tolist()
    by_id = {}

    def loop():
        for frame_id, data in zip(ids, payloads):
            frame = by_id.get(frame_id)
            if frame is None:
                frame = by_id[frame_id] = cm.frame_by_id(canmatrix.ArbitrationId(frame_id))
            {name: s.phys_value for name, s in frame.decode(data).items()}
    return timed(loop)


def decode_bench(tmp):
    log = os.path.join(tmp, "in.log")
    subprocess.run([anglegw_cli, "simulate", "--duration", str(frames // 1000), "--output", log], check=True,
                   stdout=subprocess.DEVNULL)
    db = anglegw.Database.load(shipped_dbc)
    n = len(anglegw.read_log(log))
    print(f"decode: {n} frames, {os.path.getsize(log)} B candump; load {os.getloadavg()[0]:.1f}; rounds {rounds}")
    runs = {k: [] for k in ("decode_log", "read_log", "decode_log_arrays", "cli_json", "cli_csv")}
    for _ in range(rounds):
        runs["decode_log"].append(timed(lambda: db.decode_log(log, as_dataframe=False)))
        runs["cli_json"].append(timed_command([anglegw_cli, "dbc", "decode", shipped_dbc, log]))
        runs["cli_csv"].append(timed_command([anglegw_cli, "dbc", "decode", "--format", "csv", "--message",
                                              "SENSOR_RAW", shipped_dbc, log]))
        columns = {}
        runs["read_log"].append(timed(lambda: columns.setdefault("f", anglegw.read_log(log))))
        runs["decode_log_arrays"].append(timed(lambda: db.decode_log(columns["f"], as_dataframe=False)))
    canmatrix = canmatrix_per_frame(log, min(sample, n))
    cm_cpu_per_frame = canmatrix[0] / min(sample, n)
    result = {k: median(v) for k, v in runs.items()}
    d_cpu, d_wall = result["decode_log"]
    print(f"  decode_log(path)            cpu {d_cpu:.3f} s  wall {d_wall:.3f} s  {1e9 * d_cpu / n:.0f} ns/frame")
    for key, label in (("read_log", "read_log(path)"), ("decode_log_arrays", "decode_log(read_log columns)"),
                       ("cli_json", "anglegw dbc decode (JSON)"), ("cli_csv", "anglegw dbc decode --format csv")):
        c, w = result[key]
        print(f"  {label:<28} cpu {c:.3f} s  wall {w:.3f} s  {1e9 * c / n:.0f} ns/frame")
    print(f"  canmatrix, per frame ({min(sample, n)} frames) cpu {1e6 * cm_cpu_per_frame:.2f} us/frame"
          f" -> {cm_cpu_per_frame * n:.1f} s for {n} frames")
    print(f"  decode_log vs canmatrix: {cm_cpu_per_frame * n / d_cpu:.0f}x faster per frame")
    for key in ("cli_json", "cli_csv"):
        print(f"  decode_log / {key}: {d_cpu / result[key][0]:.2f} (CPU time ratio; below 1: faster)")


def batch_bench(tmp):
    paths = []
    for i in range(16):
        path = os.path.join(tmp, f"bench{i:02d}.log")
        subprocess.run([anglegw_cli, "simulate", "--bench", "stepping", "--positions", "36", "--duration", "11",
                        "--seed", str(i + 1), "--output", path], check=True, stdout=subprocess.DEVNULL)
        paths.append(path)
    import distributed
    print(f"batch: 16 stepping-bench logs of {len(anglegw.read_log(paths[0]))} frames; "
          f"load {os.getloadavg()[0]:.1f}")
    serial = [timed(lambda: batch.run(paths, as_dataframe=False))[1] for _ in range(rounds)]
    s = statistics.median(serial)
    print(f"  serial loop                 wall {s:.3f} s  ({1e3 * s / 16:.1f} ms per log)")
    for workers in (1, 2):
        with distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                      dashboard_address=None, worker_dashboard_address=None,
                                      local_directory=tmp) as cluster, \
                distributed.Client(cluster) as client:
            batch.run(paths[:workers], client=client, as_dataframe=False)  # workers import anglegw first
            walls = [timed(lambda: batch.run(paths, client=client, as_dataframe=False))[1] for _ in range(rounds)]
        w = statistics.median(walls)
        print(f"  LocalCluster, {workers} worker{'s' if workers > 1 else ' '}      wall {w:.3f} s  "
              f"speed-up {s / w:.2f}x  overhead per log vs serial {1e3 * (w * workers - s) / 16:+.1f} ms")


if __name__ == "__main__":  # Dask's worker processes import this file again
    with tempfile.TemporaryDirectory(prefix="anglegw-pybench.") as folder:
        if os.environ.get("PYBENCH_ONLY") != "batch":
            decode_bench(folder)
        if os.environ.get("PYBENCH_ONLY") != "decode":
            batch_bench(folder)
