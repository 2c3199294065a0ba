"""read_log (candump, ASC, BLF: the same frames; python-can reads the same), errors naming
file:line:col as the CLI does, and replay equal to `anglegw run --replay`."""

import numpy as np
import pytest

import anglegw


@pytest.fixture(scope="module")
def three_formats(cli, bench_logs, tmp_path_factory):
    folder = tmp_path_factory.mktemp("formats")
    paths = {"candump": bench_logs["continuous"]}
    for ext in ("asc", "blf"):
        paths[ext] = folder / f"bench.{ext}"
        cli("convert", bench_logs["continuous"], paths[ext])
    return paths


def test_the_three_formats_read_the_same_frames(three_formats):
    logs = {name: anglegw.read_log(path) for name, path in three_formats.items()}
    reference = logs["candump"]
    assert len(reference) > 4000 and reference.format == "candump"
    assert reference.data.shape == (len(reference), 64) and reference.data.dtype == np.uint8
    for name, frames in logs.items():
        assert frames.format == name
        assert np.array_equal(frames.id, reference.id), name
        assert np.array_equal(frames.length, reference.length), name
        assert np.array_equal(frames.data, reference.data), name
        assert np.array_equal(frames.extended, reference.extended), name
        # ASC keeps microseconds against the log's start, BLF nanoseconds; candump has microseconds.
        assert np.abs(frames.timestamp_ns - reference.timestamp_ns).max() < 1000, name
        assert frames.interfaces == ["vcan0"] if name == "candump" else frames.interfaces == ["can0"]


def test_python_can_reads_the_same_frames(three_formats):
    import can
    for name, reader in (("asc", can.ASCReader), ("blf", can.BLFReader)):
        ours = anglegw.read_log(three_formats[name])
        theirs = list(reader(str(three_formats[name])))
        assert len(theirs) == len(ours), name
        assert [m.arbitration_id for m in theirs] == ours.id.tolist(), name
        assert all(bytes(m.data) == ours.payload(i) for i, m in enumerate(theirs)), name


def test_a_malformed_log_raises_file_line_col_as_the_cli(cli, tmp_path):
    log = tmp_path / "bad.log"
    log.write_text("(1700000000.000000) vcan0 0A0#5100A3275400C409\n(1700000000.001000) vcan0 0A0#51ZZ\n")
    with pytest.raises(anglegw.BadDataError) as raised:
        anglegw.read_log(log)
    message = str(raised.value)
    assert message.startswith(f"{log}:2:")
    assert message in cli("convert", log, tmp_path / "out.log", check=False).stderr
    with pytest.raises(anglegw.BadDataError, match=f"{log}:2:"):
        anglegw.Database.load().decode_log(log)
    skipped = anglegw.read_log(log, skip_malformed=True)
    assert len(skipped) == 1 and skipped.malformed == 1 and skipped.first_errors[0].startswith(f"{log}:2:")
    with pytest.raises(anglegw.IoError, match="missing.log"):
        anglegw.read_log(tmp_path / "missing.log")
    with pytest.raises(anglegw.IoError, match="directory"):
        anglegw.read_log(tmp_path)
    blf = tmp_path / "bad.blf"
    blf.write_bytes(b"LOGG" + b"\x90\x00\x00\x00" + b"\x00" * 40)
    with pytest.raises(anglegw.BadDataError, match=str(blf)):
        anglegw.read_log(blf)


def test_decode_log_from_a_file_equals_decode_log_from_columns(three_formats):
    db = anglegw.Database.load()
    for path in three_formats.values():
        from_file = db.decode_log(path, as_dataframe=False)
        from_columns = db.decode_log(anglegw.read_log(path), as_dataframe=False)
        assert from_file.keys() == from_columns.keys() == {"SENSOR_RAW", "REF_ANGLE"}
        for message, table in from_file.items():
            for column, values in table.items():
                assert np.array_equal(values, from_columns[message][column]), (path, message, column)
    only = db.decode_log(three_formats["blf"], messages=["REF_ANGLE"], as_dataframe=False)
    assert list(only) == ["REF_ANGLE"]
    with pytest.raises(anglegw.UsageError, match="no message 'NOPE'"):
        db.decode_log(three_formats["blf"], messages=["NOPE"])


def test_replay_equals_the_cli(cli, bench_logs, tmp_path):
    log = bench_logs["stepping"]
    cli_out = tmp_path / "cli.log"
    cli("run", "--replay", log, "--output", cli_out, "--calib", tmp_path / "none.json")
    result = anglegw.replay(log, calib=tmp_path / "none.json")
    expected = anglegw.read_log(cli_out)
    assert result.input_records == len(anglegw.read_log(log))
    assert result.output_frames == len(expected) == len(result.frames) > 1000
    assert np.array_equal(result.frames.id, expected.id)
    assert np.array_equal(result.frames.data, expected.data)
    assert np.array_equal(result.frames.timestamp_ns // 1000, expected.timestamp_ns // 1000)
    sensor = result.stats["sensors"][0]
    assert sensor["received"] == sensor["used"] == 6100
    assert any("runs uncalibrated" in line for line in result.log)  # no store
    py_out = tmp_path / "py.log"
    written = anglegw.replay(log, py_out, calib=tmp_path / "none.json")
    assert written.frames is None and py_out.read_bytes() == cli_out.read_bytes()


def test_replay_with_a_bad_config_raises_file_line_col(bench_logs, tmp_path):
    config = tmp_path / "gateway.toml"
    config.write_text("[gateway]\nstats_interval_s = -4\n")
    with pytest.raises(anglegw.BadDataError, match=f"^{config}:2:"):
        anglegw.replay(bench_logs["stepping"], config=config)


def test_decode_log_gives_dataframes_only_with_pandas(bench_logs):
    db = anglegw.Database.load()
    columns = db.decode_log(bench_logs["stepping"], as_dataframe=False)
    try:
        import pandas
    except ImportError:  # python3-pandas is optional: asking for a DataFrame says what is missing
        with pytest.raises(anglegw.UsageError, match="python3-pandas"):
            db.decode_log(bench_logs["stepping"], as_dataframe=True)
        assert isinstance(db.decode_log(bench_logs["stepping"])["SENSOR_RAW"], dict)
        return
    frames = db.decode_log(bench_logs["stepping"])
    assert isinstance(frames["SENSOR_RAW"], pandas.DataFrame)
    for message, table in columns.items():
        for column, values in table.items():
            assert np.array_equal(frames[message][column].to_numpy(), values, equal_nan=True), (message, column)
