"""Database, decode, encode and decode_log: every value equal to cantools' golden vectors (exact) and
to canmatrix (Debian's python3-canmatrix, per frame) on the shipped DBC and the corpus."""

import collections
import decimal
import json
import math

import numpy as np
import pytest

import anglegw
from conftest import SOURCE_DIR, require_shared

SHIPPED_DBC = SOURCE_DIR / "dbc" / "anglegw.dbc"


def test_the_shipped_dbc_is_built_in_and_read_only():
    built_in, from_file = anglegw.Database.load(), anglegw.Database.load(SHIPPED_DBC)
    assert [m.name for m in built_in.messages] == [m.name for m in from_file.messages]
    raw = built_in.message("SENSOR_RAW")
    assert raw.frame_id == 0xA0 and raw.length == 8 and not raw.is_extended_frame
    x = raw.signal("X_RAW")
    assert (x.length, x.is_signed, x.factor, x.minimum, x.maximum) == (16, True, 1.0, -32768.0, 32767.0)
    assert built_in.message(0xA0).name == "SENSOR_RAW"
    with pytest.raises(AttributeError):
        raw.name = "OTHER"
    with pytest.raises(AttributeError):
        x.factor = 2.0
    with pytest.raises(anglegw.UsageError, match="no message 'NOPE'"):
        built_in.message("NOPE")


def test_encode_decode_round_trip_and_errors():
    db = anglegw.Database.load()
    values = {"CRC": 0x5A, "COUNTER": 3, "SENSOR_STATUS": 0, "X_RAW": -1234, "Y_RAW": 32767, "TEMPERATURE": 41.5}
    data = db.encode("SENSOR_RAW", values)
    assert len(data) == 8
    assert db.decode("SENSOR_RAW", data) == values
    assert db.decode(0xA0, data) == values
    with pytest.raises(anglegw.BadDataError, match="X_RAW"):
        db.encode("SENSOR_RAW", dict(values, X_RAW=40000))
    with pytest.raises(anglegw.BadDataError):
        db.encode("SENSOR_RAW", {"X_RAW": 1})  # the others missing
    clamped = db.decode("SENSOR_RAW", db.encode("SENSOR_RAW", {"X_RAW": 40000}, strict=False))
    assert clamped["X_RAW"] == 32767
    with pytest.raises(anglegw.UsageError, match="no signal 'NOPE'"):
        db.encode("SENSOR_RAW", {"NOPE": 1})


def test_a_bad_dbc_raises_the_clis_message(cli, tmp_path):
    bad = tmp_path / "bad.dbc"
    bad.write_text('VERSION ""\n\nBO_ 100 MSG: 8 ECU\n SG_ S : 0|8@1+ (1,0) [0|0] "" X\nBO_ oops\n')
    with pytest.raises(anglegw.BadDataError) as raised:
        anglegw.Database.load(bad)
    message = str(raised.value)
    assert message.startswith(f"{bad}:5:5: ")
    assert message in cli("dbc", "check", bad, check=False).stderr
    with pytest.raises(anglegw.BadDataError, match=r"^<text>:1:5: expected a message id"):
        anglegw.Database.from_string("BO_ x", name="<text>")
    with pytest.raises(anglegw.IoError, match="missing.dbc"):
        anglegw.Database.load(tmp_path / "missing.dbc")
    with pytest.raises(anglegw.IoError, match="directory"):
        anglegw.Database.load(tmp_path)


def golden_vectors(corpus):
    by_file = collections.defaultdict(list)
    with open(corpus / "golden" / "cantools-golden.jsonl") as lines:
        for line in lines:
            vector = json.loads(line)
            if vector["kind"] == "decode":
                by_file[vector["file"]].append(vector)
    return by_file


def dbc_path(corpus, name):
    for folder in ("cantools", "opendbc"):
        if (corpus / folder / name).is_file():
            return corpus / folder / name
    raise AssertionError(name)


def same(got, want):
    if isinstance(want, str):  # "NaN", "Infinity", "-Infinity"
        want = float(want)
    if isinstance(want, float) and math.isnan(want):
        return isinstance(got, float) and math.isnan(got)
    return got == want and type(got) is type(want) if isinstance(want, int) else float(got) == want


def test_decode_equals_cantools_golden_vectors_on_the_corpus():
    corpus = require_shared()
    checked = 0
    for name, vectors in golden_vectors(corpus).items():
        db = anglegw.Database.load(dbc_path(corpus, name))
        for v in vectors:
            got = db.decode(v["frame_id"], bytes.fromhex(v["data"]), extended=v["extended"])
            assert got.keys() == v["signals"].keys(), (name, v["message"])
            for signal, want in v["signals"].items():
                assert same(got[signal], want), (name, v["message"], signal, got[signal], want)
                checked += 1
    assert checked > 50000


def test_decode_log_columns_equal_the_golden_vectors():
    """The columnar path (arrays in, a column per signal out) over every golden decode vector."""
    corpus = require_shared()
    rows = 0
    for name, vectors in golden_vectors(corpus).items():
        db = anglegw.Database.load(dbc_path(corpus, name))
        data = np.zeros((len(vectors), 64), dtype=np.uint8)
        for i, v in enumerate(vectors):
            payload = bytes.fromhex(v["data"])
            data[i, : len(payload)] = np.frombuffer(payload, dtype=np.uint8)
        frames = {"timestamp_ns": np.arange(len(vectors), dtype=np.int64),
                  "id": np.array([v["frame_id"] for v in vectors], dtype=np.uint32),
                  "extended": np.array([v["extended"] for v in vectors]),
                  "flags": np.array([1 if v["is_fd"] else 0 for v in vectors], dtype=np.uint8),
                  "length": np.array([len(v["data"]) // 2 for v in vectors], dtype=np.uint8), "data": data}
        tables = db.decode_log(frames, as_dataframe=False)
        seen = collections.Counter()
        for v in vectors:
            table = tables[v["message"]]
            row = seen[v["message"]]
            seen[v["message"]] += 1
            for signal, column in table.items():
                if signal in ("timestamp_ns", "decode_flags"):
                    continue
                if signal in v["signals"]:
                    want = v["signals"][signal]
                    want = float(want) if isinstance(want, str) else want
                    got = column[row]
                    assert (math.isnan(want) and math.isnan(got)) if isinstance(want, float) and math.isnan(want) \
                        else got == want, (name, v["message"], signal, got, want)
                elif column.dtype == np.float64:
                    assert math.isnan(column[row]), (name, v["message"], signal, "absent must be NaN")
            rows += 1
    assert rows > 20000


def canmatrix_db(path):
    import canmatrix.formats
    return next(iter(canmatrix.formats.loadp(str(path)).values()))


def canmatrix_decode(frame, data):
    return {name: value.phys_value for name, value in frame.decode(data).items()}


def close(ours, theirs):
    theirs = float(theirs) if isinstance(theirs, decimal.Decimal) else theirs
    return math.isclose(float(ours), float(theirs), rel_tol=1e-12, abs_tol=1e-12)


def test_decode_log_equals_canmatrix_on_the_shipped_dbc(bench_logs):
    db = anglegw.Database.load(SHIPPED_DBC)
    cm = canmatrix_db(SHIPPED_DBC)
    frames = anglegw.read_log(bench_logs["stepping"])
    tables = db.decode_log(frames, as_dataframe=False)
    rows = collections.Counter()
    compared = 0
    for i in range(len(frames)):
        message = db.message(int(frames.id[i]), extended=bool(frames.extended[i]))
        row = rows[message.name]
        rows[message.name] += 1
        theirs = canmatrix_decode(cm.frame_by_name(message.name), frames.payload(i))
        for signal, value in theirs.items():
            assert close(tables[message.name][signal][row], value), (message.name, signal)
            compared += 1
    assert compared > 10000


def extended_multiplexing(db_message):
    return any(s.multiplexer is not None and s.is_multiplexer for s in db_message.signals) or \
        sum(1 for s in db_message.signals if s.is_multiplexer) > 1


def test_decode_equals_canmatrix_on_the_corpus():
    """canmatrix per frame on every corpus file it loads; its known extended-multiplexing bugs
    (see ../shared/dbc-corpus/golden/README.md) and float signals it cannot decode are left out."""
    corpus = require_shared()
    compared = 0
    for name, vectors in golden_vectors(corpus).items():
        try:
            cm = canmatrix_db(dbc_path(corpus, name))
        except Exception:  # noqa: BLE001 - canmatrix refuses some files cantools and anglegw load
            continue
        db = anglegw.Database.load(dbc_path(corpus, name))
        for v in vectors[:40]:
            message = db.message(v["frame_id"], extended=v["extended"])
            if extended_multiplexing(message) or v.get("float_special") or v.get("mux_fixed"):
                continue
            frame = cm.frame_by_name(message.name)
            if frame is None or any(s.is_float for s in message.signals):
                continue
            ours = db.decode(v["frame_id"], bytes.fromhex(v["data"]), extended=v["extended"])
            theirs = canmatrix_decode(frame, bytes.fromhex(v["data"]))
            for signal, value in ours.items():
                if signal in theirs:
                    assert close(value, theirs[signal]), (name, message.name, signal, value, theirs[signal])
                    compared += 1
    assert compared > 3000
