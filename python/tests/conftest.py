"""The pytest suite of the Python package: run by vcan-scripts/test.sh after the C++ tests.

    /usr/bin/python3 -m pytest python/tests                 # the ci build (build/ci)
    ANGLEGW_BUILD_DIR=build/release /usr/bin/python3 -m pytest python/tests

The package is imported from <build>/python and the CLI used for comparisons is <build>/bin/anglegw,
so the suite tests exactly what that build made. Tests reading ../shared skip, saying so, only when
it is absent.
"""

import os
import pathlib
import subprocess
import sys

import pytest

SOURCE_DIR = pathlib.Path(__file__).resolve().parents[2]
BUILD_DIR = pathlib.Path(os.environ.get("ANGLEGW_BUILD_DIR", SOURCE_DIR / "build" / "ci")).resolve()
SHARED_DIR = SOURCE_DIR.parent / "shared"
CLI = BUILD_DIR / "bin" / "anglegw"

sys.path.insert(0, str(BUILD_DIR / "python"))
# Processes started by the tests (Dask's workers) import the same build.
os.environ["PYTHONPATH"] = os.pathsep.join(filter(None, [str(BUILD_DIR / "python"), os.environ.get("PYTHONPATH")]))


def require_shared():
    """Skips the test when ../shared (the DBC corpus) is absent: the one skip the project allows."""
    if not (SHARED_DIR / "dbc-corpus").is_dir():
        pytest.skip(f"{SHARED_DIR}/dbc-corpus is absent on this machine")
    return SHARED_DIR / "dbc-corpus"


def run_cli(*args, check=True, cwd=None):
    """Runs the built anglegw; returns the CompletedProcess (text)."""
    result = subprocess.run([str(CLI), *map(str, args)], capture_output=True, text=True, cwd=cwd)
    if check and result.returncode != 0:
        raise AssertionError(f"anglegw {' '.join(map(str, args))} exited {result.returncode}: {result.stderr}")
    return result


@pytest.fixture(scope="session")
def cli():
    assert CLI.is_file(), f"{CLI} is not built"
    return run_cli


@pytest.fixture(scope="session")
def bench_logs(tmp_path_factory):
    """Simulated EOL bench logs (the CLI's simulator): a stepping and a continuous bench."""
    folder = tmp_path_factory.mktemp("bench")
    stepping = folder / "stepping.log"
    continuous = folder / "continuous.log"
    run_cli("simulate", "--bench", "stepping", "--positions", "24", "--duration", "6.1", "--seed", "7",
            "--output", stepping)
    run_cli("simulate", "--bench", "continuous", "--bench-speed", "120", "--duration", "4", "--seed", "11",
            "--output", continuous)
    return {"stepping": stepping, "continuous": continuous}
