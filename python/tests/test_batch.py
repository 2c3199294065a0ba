"""anglegw.batch on a Dask LocalCluster (2 worker processes, loopback only, no dashboard) over 16
logs: the same table as the serial loop."""

import numpy as np
import pytest

from anglegw import batch


@pytest.fixture(scope="module")
def fleet(cli, tmp_path_factory):
    """16 logs: stepping and continuous benches with their own seeds, one sensor log without a
    reference encoder, one with injected faults (the simulator's fault model)."""
    folder = tmp_path_factory.mktemp("fleet")
    paths = []
    for i in range(16):
        path = folder / f"log{i:02d}.log"
        if i == 14:
            cli("simulate", "--duration", "1.5", "--seed", str(100 + i), "--output", path)
        elif i == 15:
            from conftest import SOURCE_DIR
            cli("simulate", "--config", SOURCE_DIR / "sim/configs/simulate-faults.toml", "--duration", "1.5",
                "--seed", str(100 + i), "--output", path)
        elif i % 2 == 0:
            cli("simulate", "--bench", "stepping", "--positions", "12", "--duration", "1.3", "--dwell", "0.08",
                "--move", "0.025", "--seed", str(100 + i), "--output", path)
        else:
            cli("simulate", "--bench", "continuous", "--bench-speed", "400", "--duration", "1.2", "--seed",
                str(100 + i), "--output", path)
        paths.append(str(path))
    return paths


def equal_tables(a, b):
    assert a.keys() == b.keys()
    for name in a:
        if a[name].dtype.kind == "f":
            assert np.array_equal(a[name], b[name], equal_nan=True), name
        else:
            assert np.array_equal(a[name], b[name]), name


def test_a_local_cluster_gives_the_serial_table(fleet, tmp_path):
    distributed = pytest.importorskip("distributed")  # install-deps installs it: test.sh fails on a skip
    serial = batch.run(fleet, as_dataframe=False)
    assert list(serial["path"]) == fleet
    benches = [i for i in range(14)]
    assert np.all(serial["samples"][benches] > 100), serial["calibration_error"]
    assert np.all(serial["angle_error_rms_deg"][benches] < 0.05), serial["angle_error_rms_deg"]
    assert np.isnan(serial["residual_rms_deg"][14]) and serial["reference_frames"][14] == 0
    assert serial["faults"][15] > 0 and np.all(serial["faults"][:14] == 0)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, worker_dashboard_address=None,
                                  local_directory=str(tmp_path)) as cluster, \
            distributed.Client(cluster) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        assert all(address.startswith("tcp://127.0.0.1:") for address in client.scheduler_info()["workers"])
        parallel = batch.run(fleet, client=client, as_dataframe=False)
    equal_tables(parallel, serial)
