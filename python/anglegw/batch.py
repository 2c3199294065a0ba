"""Fleet-scale log processing: decode, calibration report and replay of many logs on Dask.

    from dask.distributed import Client
    from anglegw import batch

    client = Client("tcp://scheduler.example:8786")   # a real cluster (or a LocalCluster)
    table = batch.run(paths, client=client)            # one task per log, nothing shared
    serial = batch.run(paths)                          # the same table, in this process

Each log is one task (process_log): nothing is shared between tasks but the options, so the work
scales with the workers; the workers need the anglegw package and read the logs by their paths
(a shared file system or object store mount). The result is one table with a row per log, in the
order of `paths`: a dict of numpy columns, or a pandas DataFrame when pandas is installed.
"""

from __future__ import annotations

import os
import tempfile
from typing import Any, Dict, List, Mapping, Optional, Sequence

import numpy as np

import anglegw

# The row of one log; every value a number (NaN when it does not apply) or a string.
COLUMNS = (
    "path", "frames", "sensor_frames", "reference_frames", "faults", "calibration_error",
    "samples", "residual_rms_deg", "residual_peak_deg", "crb_rms_deg", "offset_x", "offset_y",
    "amplitude_x", "amplitude_y", "phase_shift_deg", "output_frames", "angles", "angles_valid",
    "angle_error_rms_deg", "angle_error_max_deg",
)

# The gateway's counters of frames it could not use (replay --stats, per sensor).
FAULT_COUNTERS = ("rejected_crc", "rejected_length", "rejected_repeated", "lost", "status_faults", "signal_faults",
                  "step_faults", "stuck_faults", "radius_faults", "input_timeouts", "saturated")


def _wrap(angle_deg: np.ndarray) -> np.ndarray:
    return (angle_deg + 180.0) % 360.0 - 180.0


def _angle_errors(angle_out: Mapping[str, np.ndarray], reference: Mapping[str, np.ndarray]) -> np.ndarray:
    """Published valid angles minus the reference encoder's angle at the same time: linear
    interpolation of the unwrapped reference, only between two REF_ANGLE frames at rest when the
    bench is a stepping one (a moving table's angle between frames is not known)."""
    valid = angle_out["ANGLE_VALID"] == 1
    t_out = angle_out["timestamp_ns"][valid]
    published = angle_out["ANGLE"][valid]
    t_ref = reference["timestamp_ns"]
    if len(t_ref) < 2 or len(t_out) == 0:
        return np.empty(0)
    ref = np.degrees(np.unwrap(np.radians(reference["REF_ANGLE"])))
    at = np.interp(t_out, t_ref, ref)
    after = np.clip(np.searchsorted(t_ref, t_out, side="right"), 1, len(t_ref) - 1)
    inside = (t_out >= t_ref[0]) & (t_out <= t_ref[-1])
    in_position = reference["REF_IN_POSITION"] == 1
    if in_position.any():
        inside &= in_position[after - 1] & in_position[after] & (ref[after - 1] == ref[after])
    return _wrap(published[inside] - at[inside])


def process_log(path: str, method: str = "nllsq", config: Optional[str] = None,
                dbc: Optional[str] = None) -> Dict[str, Any]:
    """One log: its frames decoded, the EOL calibration it supports (when it holds the reference
    encoder's REF_ANGLE), and the gateway's replay with that calibration; the angle error of the
    published angles against the reference. Deterministic: the same log gives the same row."""
    db = anglegw.Database.load(dbc)
    row: Dict[str, Any] = {name: float("nan") for name in COLUMNS}
    row["path"] = os.fspath(path)
    row["calibration_error"] = ""
    frames = anglegw.read_log(path)
    tables = db.decode_log(frames, messages=["SENSOR_RAW", "REF_ANGLE"], as_dataframe=False)
    raw, ref = tables["SENSOR_RAW"], tables["REF_ANGLE"]
    row.update(frames=len(frames), sensor_frames=len(raw["timestamp_ns"]), reference_frames=len(ref["timestamp_ns"]))
    with tempfile.TemporaryDirectory(prefix="anglegw-batch.") as folder:
        store = os.path.join(folder, "anglegw-calib.json")
        if len(ref["timestamp_ns"]) > 0:
            ok = raw["SENSOR_STATUS"] == 0
            try:
                cal = anglegw.calibrate(raw["X_RAW"][ok], raw["Y_RAW"][ok], ref["REF_ANGLE"], method=method,
                                        temperature=raw["TEMPERATURE"][ok], timestamps_ns=raw["timestamp_ns"][ok],
                                        ref_timestamps_ns=ref["timestamp_ns"],
                                        ref_in_position=ref["REF_IN_POSITION"] == 1)
                report = cal.report
                for key in ("samples", "residual_rms_deg", "residual_peak_deg", "crb_rms_deg", "offset_x", "offset_y",
                            "amplitude_x", "amplitude_y", "phase_shift_deg"):
                    row[key] = float("nan") if report.get(key) is None else float(report[key])
                anglegw.CalibrationStore(store).write(cal)
            except anglegw.BadDataError as error:  # a log that does not determine the model: said, not fatal
                row["calibration_error"] = str(error)
        result = anglegw.replay(path, config=config, dbc=dbc, calib=store)
    sensors = result.stats["sensors"]
    row["faults"] = sum(int(sensor.get(counter, 0)) for sensor in sensors for counter in FAULT_COUNTERS)
    row["output_frames"] = result.output_frames
    out = db.decode_log(result.frames, messages=["ANGLE_OUT"], as_dataframe=False)["ANGLE_OUT"]
    row["angles"] = len(out["timestamp_ns"])
    row["angles_valid"] = int((out["ANGLE_VALID"] == 1).sum())
    errors = _angle_errors(out, ref)
    if len(errors) > 0:
        row["angle_error_rms_deg"] = float(np.sqrt(np.mean(errors**2)))
        row["angle_error_max_deg"] = float(np.max(np.abs(errors)))
    return row


def _table(rows: Sequence[Mapping[str, Any]], as_dataframe: Optional[bool]):
    columns = {name: np.array([row[name] for row in rows]) for name in COLUMNS}
    try:
        import pandas
    except ImportError:
        pandas = None
    if as_dataframe is None:
        as_dataframe = pandas is not None
    if as_dataframe:
        if pandas is None:
            raise anglegw.UsageError("batch.run: as_dataframe needs pandas (Debian: python3-pandas)")
        return pandas.DataFrame(columns)
    return columns


def run(paths: Sequence[str], client=None, method: str = "nllsq", config: Optional[str] = None,
        dbc: Optional[str] = None, as_dataframe: Optional[bool] = None):
    """process_log over every path: on the Dask `client`'s cluster (one task per log), or, without
    a client, one after the other in this process. The same table either way."""
    paths = [os.fspath(p) for p in paths]
    if client is None:
        rows: List[Mapping[str, Any]] = [process_log(p, method, config, dbc) for p in paths]
    else:
        futures = client.map(process_log, paths, method=method, config=config, dbc=dbc, pure=False)
        rows = client.gather(futures)
    return _table(rows, as_dataframe)
