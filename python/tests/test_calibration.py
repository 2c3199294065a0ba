"""calibrate / apply / CalibrationStore: the same numbers as `anglegw calibrate --json` on the same
samples, an independent generator's sensor recovered, stores that round-trip and that the CLI reads."""

import json
import math

import numpy as np
import pytest

import anglegw

# Fields the CLI adds about the log file itself (not about the samples).
LOG_FIELDS = {"log_malformed_records", "log_skipped_lines"}


def bench_arrays(path):
    """The samples of a bench log as arrays, through read_log and decode_log (what a user does)."""
    db = anglegw.Database.load()
    tables = db.decode_log(path, messages=["SENSOR_RAW", "REF_ANGLE"], as_dataframe=False)
    raw, ref = tables["SENSOR_RAW"], tables["REF_ANGLE"]
    ok = raw["SENSOR_STATUS"] == 0
    return dict(x=raw["X_RAW"][ok], y=raw["Y_RAW"][ok], temperature=raw["TEMPERATURE"][ok],
                timestamps_ns=raw["timestamp_ns"][ok], ref=ref["REF_ANGLE"], ref_timestamps_ns=ref["timestamp_ns"],
                ref_in_position=ref["REF_IN_POSITION"] == 1)


def cli_json(cli, log, *flags):
    return json.loads(cli("calibrate", "--log", log, "--json", *flags).stdout)


@pytest.mark.parametrize("bench,method,harmonics", [
    ("stepping", "nllsq", None), ("stepping", "dft", None), ("stepping", "nllsq", 3), ("stepping", "ellipse", None),
    ("stepping", "minmax", None), ("continuous", "nllsq", None)])
def test_calibrate_equals_the_cli_json(cli, bench_logs, bench, method, harmonics):
    log = bench_logs[bench]
    flags = ["--method", method] + ([] if harmonics is None else ["--harmonics", str(harmonics)])
    expected = cli_json(cli, log, *flags)
    samples = bench_arrays(log)  # the reference too: reference-free fits report residuals against it
    got = anglegw.calibrate(method=method, harmonics=harmonics, **samples).report
    for key in LOG_FIELDS:
        expected.pop(key)
    assert got == expected  # every number to the last bit


@pytest.mark.parametrize("method", ["ellipse", "minmax"])
def test_reference_free_methods_need_no_reference(bench_logs, method):
    samples = bench_arrays(bench_logs["stepping"])
    report = anglegw.calibrate(samples["x"], samples["y"], method=method).report
    assert report["bench"] == "none" and report["paired"] == 0 and report["residual_rms_deg"] is None
    assert abs(report["amplitude_x"] - 10000) < 20 and abs(report["offset_x"] - 150) < 10


def generated_sensor(seed, n=720, noise=2.0):
    """An independent generator (not the project's simulator): the sensor model with a 3rd harmonic."""
    rng = np.random.default_rng(seed)
    print(f"seed {seed}")
    theta = np.repeat(np.arange(0.0, 360.0, 360.0 / 36), n // 36)  # a stepping bench, 36 positions
    t = np.radians(theta)
    truth = dict(offset_x=120.0, offset_y=-75.0, amplitude_x=9000.0, amplitude_y=9300.0, phase_x_deg=-0.4,
                 phase_y_deg=0.8)
    x = truth["amplitude_x"] * np.cos(t + math.radians(truth["phase_x_deg"])) + truth["offset_x"] + 40 * np.cos(3 * t)
    y = truth["amplitude_y"] * np.sin(t + math.radians(truth["phase_y_deg"])) + truth["offset_y"] + 40 * np.sin(3 * t)
    x = np.round(x + rng.normal(0, noise, x.shape))
    y = np.round(y + rng.normal(0, noise, y.shape))
    return theta, x, y, truth


@pytest.mark.parametrize("method", ["nllsq", "dft"])
def test_calibrate_recovers_an_independently_generated_sensor(method):
    theta, x, y, truth = generated_sensor(seed=2024)
    cal = anglegw.calibrate(x, y, theta, method=method)
    report = cal.report
    assert report["bench"] == "stepping" and report["samples"] == len(x)
    for key, value in truth.items():
        tolerance = 0.05 if key.startswith("phase") else 2.0
        assert abs(report[key] - value) < tolerance, (key, report[key], value)
    angles = anglegw.apply(cal, x, y)
    error = (angles.angle_deg - theta + 180.0) % 360.0 - 180.0
    assert angles.ok.all()
    assert np.sqrt(np.mean(error**2)) < 0.03  # the 3rd harmonic (0.45 %) corrected, noise left
    fundamental_only = anglegw.apply(anglegw.calibrate(x, y, theta, method=method, harmonics=1), x, y)
    error_1 = (fundamental_only.angle_deg - theta + 180.0) % 360.0 - 180.0
    assert np.sqrt(np.mean(error_1**2)) > 3 * np.sqrt(np.mean(error**2))


def test_calibrate_refuses_what_does_not_determine_the_model():
    theta, x, y, _ = generated_sensor(seed=5)
    arc = theta < 60
    with pytest.raises(anglegw.BadDataError, match="coverage"):
        anglegw.calibrate(x[arc], y[arc], theta[arc])
    with pytest.raises(anglegw.UsageError, match="needs the reference"):
        anglegw.calibrate(x, y, method="nllsq")
    with pytest.raises(anglegw.UsageError, match="method"):
        anglegw.calibrate(x, y, theta, method="magic")
    with pytest.raises(anglegw.UsageError, match="values for"):
        anglegw.calibrate(x, y[:-1], theta)


def test_store_round_trip_and_the_cli_reads_it(cli, bench_logs, tmp_path):
    samples = bench_arrays(bench_logs["stepping"])
    cal = anglegw.calibrate(**samples)
    store = anglegw.CalibrationStore(tmp_path / "anglegw-calib.json")
    assert not store.exists()
    with pytest.raises(anglegw.IoError, match="anglegw-calib.json: no calibration file and no backup"):
        store.read()
    store.write(cal)
    back = store.read()
    assert back.to_json() == cal.to_json()
    assert back.sets == cal.sets and back.report is None
    a, b = anglegw.apply(cal, samples["x"], samples["y"]), anglegw.apply(back, samples["x"], samples["y"])
    assert np.array_equal(a.angle_deg, b.angle_deg) and np.array_equal(a.radius, b.radius)
    assert anglegw.Calibration.from_json(cal.to_json()).sets == cal.sets
    # The CLI's gateway takes the Python-written store: a replay over the bench runs calibrated.
    replayed = anglegw.replay(bench_logs["stepping"], calib=store.path)
    assert replayed.stats["sensors"][0]["calibrated"] is True
    assert not any("uncalibrated" in line for line in replayed.log), replayed.log
    angles = anglegw.Database.load().decode_log(replayed.frames, messages=["ANGLE_OUT"], as_dataframe=False)
    assert len(angles["ANGLE_OUT"]["ANGLE"]) > 1000
    assert (angles["ANGLE_OUT"]["CALIBRATED"] == 1).all()
    sensor2 = anglegw.CalibrationStore(tmp_path / "anglegw-calib.json", sensor=2)
    assert sensor2.path.endswith("anglegw-calib.sensor2.json")


def test_a_store_records_its_sensor_and_unit_and_a_foreign_gateway_refuses_it(bench_logs, tmp_path):
    cal = anglegw.calibrate(**bench_arrays(bench_logs["stepping"]))
    store = anglegw.CalibrationStore(tmp_path / "anglegw-calib.json")
    store.write(cal, unit_id="SN-A17")
    back = store.read()
    assert (back.sensor_number, back.unit_id) == (1, "SN-A17")
    with pytest.raises(anglegw.UsageError, match="unit_id"):
        store.write(cal, unit_id="no spaces")
    config = tmp_path / "gateway.toml"
    config.write_text('[[sensor]]\nunit_id = "SN-B02"\n')
    with pytest.raises(anglegw.BadDataError, match="unit_id"):
        anglegw.replay(bench_logs["stepping"], config=config, calib=store.path)
    config.write_text('[[sensor]]\nunit_id = "SN-A17"\n')
    assert anglegw.replay(bench_logs["stepping"], config=config, calib=store.path).stats["sensors"][0]["calibrated"]


def test_a_corrupt_store_raises_with_the_reason(tmp_path):
    path = tmp_path / "store.json"
    path.write_text('{"schema": "anglegw-calibration", "version": 1}')
    with pytest.raises(anglegw.BadDataError, match="store.json"):
        anglegw.CalibrationStore(path).read()
    with pytest.raises(anglegw.BadDataError):
        anglegw.Calibration.from_json("not json")


@pytest.mark.parametrize("method", ["ellipse", "minmax"])
def test_temperature_plateaus_give_the_clis_sets(cli, tmp_path, method):
    """Three plateaus (-30, 25, 90 °C) with drift: one set per plateau, as the CLI makes them."""
    from conftest import SOURCE_DIR
    log = tmp_path / "plateaus.log"
    cli("simulate", "--config", SOURCE_DIR / "sim/configs/simulate-temperature-plateaus.toml", "--output", log)
    expected = cli_json(cli, log, "--method", method)
    raw = anglegw.Database.load().decode_log(log, messages=["SENSOR_RAW"], as_dataframe=False)["SENSOR_RAW"]
    ok = raw["SENSOR_STATUS"] == 0
    cal = anglegw.calibrate(raw["X_RAW"][ok], raw["Y_RAW"][ok], method=method, temperature=raw["TEMPERATURE"][ok],
                            timestamps_ns=raw["timestamp_ns"][ok])
    for key in LOG_FIELDS:
        expected.pop(key)
    assert cal.report == expected and expected["sets"] == 3
    assert [round(s["temperature_c"]) for s in cal.sets] == [-30, 25, 90]
