"""anglegw from Python: the C++ core's DBC codec, CAN logs, calibration and replay, numpy-first.

    import anglegw
    db = anglegw.Database.load("car.dbc")          # or Database.load() for the shipped anglegw.dbc
    db.decode(0x100, b"\\x01\\x02")                  # {signal: value}
    frames = anglegw.read_log("drive.blf")          # candump, ASC or BLF -> numpy columns
    tables = db.decode_log("drive.blf", messages=["ANGLE_OUT"])   # per message, numpy columns
    cal = anglegw.calibrate(x, y, ref, method="nllsq")            # as `anglegw calibrate --json`
    angles = anglegw.apply(cal, x, y).angle_deg
    anglegw.CalibrationStore("anglegw-calib.json").write(cal)
    result = anglegw.replay("bench.log")            # the gateway's pipeline over a log

Errors raise anglegw.Error subclasses (BadDataError, UsageError, IoError) carrying the CLI's
messages (`file:line:col: ...`). The C++ work runs without the GIL, so threads run in parallel.
See docs/python.md.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Union

import numpy as np

from . import _core
from ._core import BadDataError, Calibration, Database, Error, IoError, Message, Signal, UsageError

__version__ = _core.__version__
__all__ = [
    "Database", "Message", "Signal", "Frames", "read_log", "calibrate", "apply", "Angles", "Calibration",
    "CalibrationStore", "replay", "ReplayResult", "Error", "BadDataError", "UsageError", "IoError",
]

PathLike = Union[str, "os.PathLike[str]"]

_FRAME_COLUMNS = ("timestamp_ns", "id", "extended", "flags", "dlc", "length", "data", "interface", "direction")


class Frames:
    """CAN frames as numpy columns, one row per frame (no Python object per frame).

    timestamp_ns (int64, ns since the epoch), id (uint32, without flag bits), extended (bool),
    flags (uint8: 1 FD, 2 BRS, 4 ESI, 8 RTR, 16 error frame), dlc (uint8 code), length (uint8 payload
    bytes), data (N x 64 uint8, zero beyond length), interface (int16 index into `interfaces`),
    direction (uint8: 0 unknown, 1 Rx, 2 Tx). From a file also: format, records, skipped, malformed,
    first_errors, summary (the reader's counts).
    """

    def __init__(self, columns: Mapping[str, Any]):
        for name in _FRAME_COLUMNS:
            setattr(self, name, columns[name])
        self.interfaces: List[str] = list(columns.get("interfaces", []))
        self.format: Optional[str] = columns.get("format")
        self.records: int = int(columns.get("records", len(self.id)))
        self.skipped: int = int(columns.get("skipped", 0))
        self.malformed: int = int(columns.get("malformed", 0))
        self.first_errors: List[str] = list(columns.get("first_errors", []))
        self.summary: str = columns.get("summary", "")

    def __len__(self) -> int:
        return len(self.id)

    def payload(self, i: int) -> bytes:
        """Frame i's payload as bytes."""
        return bytes(self.data[i, : self.length[i]])

    def __repr__(self) -> str:
        return f"<anglegw.Frames {len(self)} frames>"


def read_log(path: PathLike, format: Optional[str] = None, skip_malformed: bool = False,
             channels: Optional[str] = None) -> Frames:
    """Reads a candump, ASC or BLF log (recognised from its content, or `format`) into Frames.

    A malformed record raises BadDataError naming `file:line:col` (ASC, candump) or
    `file:offset` (BLF), unless skip_malformed counts it (Frames.malformed, first_errors).
    channels: ASC/BLF channel numbers to interface names, "1=can0,2=vcan1" (default channel N is
    can{N-1}).
    """
    return Frames(_core.read_log(path, format, skip_malformed, channels))


def _pandas():
    try:
        import pandas  # optional: python3-pandas
    except ImportError:
        return None
    return pandas


def _decode_log(self: Database, source: Union[PathLike, Frames, Mapping[str, Any]],
                messages: Optional[Sequence[Union[str, int]]] = None, as_dataframe: Optional[bool] = None,
                format: Optional[str] = None, skip_malformed: bool = False, channels: Optional[str] = None):
    """Decodes every frame of a log into numpy columns per message.

    source: a log path (candump, ASC or BLF, streamed in constant memory besides the columns), or
    Frames (read_log's) or a mapping with the same columns. messages: names or frame ids to decode
    (default: every message of the DBC that occurs). Returns {message name: {"timestamp_ns",
    "decode_flags", signal...: column}}: float64 physical values (NaN where a frame does not carry
    the signal: another multiplexer branch or a short frame), int64/uint64 for integer signals
    wider than 53 bits. With pandas installed (or as_dataframe=True) each table is a DataFrame.
    """
    names = [self.message(m).name if not isinstance(m, str) else m for m in (messages or [])]
    if isinstance(source, (str, os.PathLike)):
        tables = self._decode_file(source, names, format, skip_malformed, channels)
    else:
        get = (lambda k: getattr(source, k)) if isinstance(source, Frames) else (lambda k: source[k])
        tables = self._decode_arrays(get("timestamp_ns"), get("id"), get("extended"), get("flags"),
                                     get("length"), get("data"), names)
    if messages is None:
        tables = {name: t for name, t in tables.items() if len(t["timestamp_ns"]) > 0}
    pandas = _pandas()
    if as_dataframe is None:
        as_dataframe = pandas is not None
    if as_dataframe:
        if pandas is None:
            raise UsageError("decode_log: as_dataframe needs pandas (Debian: python3-pandas)")
        return {name: pandas.DataFrame(columns) for name, columns in tables.items()}
    return tables


Database.decode_log = _decode_log


_ARRAY = Optional[Union[np.ndarray, Sequence[float]]]


def calibrate(x: _ARRAY, y: _ARRAY, ref: _ARRAY = None, method: str = "nllsq", harmonics: Optional[int] = None, *,
              temperature: _ARRAY = None, timestamps_ns: _ARRAY = None, ref_timestamps_ns: _ARRAY = None,
              ref_in_position: _ARRAY = None, bench: str = "auto", temperature_bins: Optional[Sequence[float]] = None,
              split_temperature: bool = True, radius_min: float = 0.8, radius_max: float = 1.2,
              window_ms: float = 20.0, latency_ms: float = 0.0, max_gap_ms: float = 50.0,
              reference_cycle_ms: Optional[float] = None, adc_range: Optional[Sequence[float]] = None) -> Calibration:
    """EOL calibration of the samples x, y (ADC counts): `anglegw calibrate` on arrays.

    method: "nllsq" or "dft" (need ref, the reference angle in degrees), "ellipse" or "minmax"
    (no reference). harmonics: highest harmonic order (default: nllsq 5, dft automatic; 1 = none).

    ref is either one angle per sample (paired samples; a stepping bench when consecutive samples
    repeat an angle, else continuous, unless `bench` says), or, with ref_timestamps_ns (and
    ref_in_position), the reference encoder's own stream as REF_ANGLE frames in a log: then the
    samples are paired as the CLI pairs them (window_ms, latency_ms, max_gap_ms, the CLI's
    --pairing-window, --ref-latency, --max-ref-gap). timestamps_ns: sample times (default 10 ms
    apart). temperature: °C per sample (default 25; sets per temperature plateau as the CLI makes
    them, temperature_bins as --temperature-bins, split_temperature=False as --no-temperature-split).
    Samples at the ADC rails (adc_range, default int16) are counted and not used.

    Returns a Calibration; .report is the dict of `anglegw calibrate --json` (parameters,
    residual_rms_deg, crb_rms_deg, sets, ...). Raises BadDataError when the samples do not determine
    the model (too few angles, partial arc, ...).
    """
    def column(values, dtype):
        return None if values is None else np.ascontiguousarray(values, dtype=dtype)

    return _core._calibrate(
        column(x, np.float64), column(y, np.float64), column(ref, np.float64), column(temperature, np.float64),
        column(timestamps_ns, np.int64), column(ref_timestamps_ns, np.int64), column(ref_in_position, np.bool_),
        method, -1 if harmonics is None else int(harmonics), bench, list(temperature_bins or []), split_temperature,
        radius_min, radius_max, window_ms, latency_ms, max_gap_ms, reference_cycle_ms,
        None if adc_range is None else (float(adc_range[0]), float(adc_range[1])))


def _report(self: Calibration) -> Optional[Dict[str, Any]]:
    """The fit's report: the object `anglegw calibrate --json` prints (None when read from a store)."""
    return json.loads(self.report_json) if self.report_json else None


Calibration.report = property(_report)


class Angles:
    """Calibrated angles: angle_deg (-180, 180], radius (1 for a perfect calibration), status (uint8:
    0 ok, 1 invalid input, 2 radius low, 3 radius high) and ok (status == 0)."""

    def __init__(self, columns: Mapping[str, np.ndarray]):
        self.angle_deg: np.ndarray = columns["angle_deg"]
        self.radius: np.ndarray = columns["radius"]
        self.status: np.ndarray = columns["status"]
        self.ok: np.ndarray = self.status == 0

    def __len__(self) -> int:
        return len(self.angle_deg)


def apply(calibration: Calibration, x: _ARRAY, y: _ARRAY, temperature: _ARRAY = None) -> Angles:
    """The gateway's apply path (offsets, amplitudes, orthogonality, harmonics, zero, radius check)
    over arrays, with the EOL sets interpolated at each sample's temperature (default: the first set's)."""
    t = None if temperature is None else np.ascontiguousarray(temperature, dtype=np.float64)
    return Angles(_core._apply(calibration, np.ascontiguousarray(x, dtype=np.float64),
                               np.ascontiguousarray(y, dtype=np.float64), t))


class CalibrationStore:
    """A calibration store file (the gateway's --calib): read() and write(calibration).

    sensor 2.. use "<stem>.sensor<N><ext>" beside it, as the gateway does. Writes are atomic (the
    store's own save: temporary file, fsync, backup, rename) and refused while a gateway holds the
    store. Reads check schema, ranges and checksum and fall back to the backup with a warning.
    """

    def __init__(self, path: PathLike, sensor: int = 1):
        self._store = _core._Store(path, sensor)

    @property
    def path(self) -> str:
        return self._store.path

    def exists(self) -> bool:
        return os.path.exists(self.path)

    def read(self) -> Calibration:
        return self._store.read()

    def write(self, calibration: Calibration, unit_id: Optional[str] = None) -> None:
        """Writes `calibration`, recording this store's sensor number and, when given, the sensor
        unit (`calibrate --unit-id`): a gateway configured with another [[sensor]] unit_id refuses it."""
        self._store.write(calibration, unit_id)

    def __repr__(self) -> str:
        return f"<anglegw.CalibrationStore {self.path}>"


class ReplayResult:
    """What replay() returns: the replay's counts (input_records, output_frames, malformed, skipped,
    time_jumps, backward_timestamps, first_errors, time_notes, ...), the gateway's counters (stats,
    the `--stats` object), its log lines (log), and the output frames (frames, when no out_path)."""

    def __init__(self, result: Mapping[str, Any]):
        self.__dict__.update({k: v for k, v in result.items() if k != "frames"})
        self.frames: Optional[Frames] = Frames(result["frames"]) if "frames" in result else None

    def __repr__(self) -> str:
        return f"<anglegw.ReplayResult {self.input_records} records in, {self.output_frames} frames out>"


def replay(in_path: PathLike, out_path: Optional[PathLike] = None, config: Optional[PathLike] = None, *,
           dbc: Optional[PathLike] = None, calib: Optional[PathLike] = None, format: Optional[str] = None,
           skip_malformed: bool = False, channels: Optional[str] = None, merge: bool = False) -> ReplayResult:
    """`anglegw run --replay IN [--output OUT] [--config CONFIG]`: the gateway's pipeline over a log.

    config: a gateway TOML (default: the built-in defaults); dbc and calib override its [gateway]
    dbc and calib. The store is read, never written. Without out_path the output frames come back
    as Frames (ReplayResult.frames); with it they are written there (.asc/.blf/.log by extension).
    """
    return ReplayResult(_core._replay(in_path, out_path, config, dbc, calib, format, skip_malformed, channels, merge))
