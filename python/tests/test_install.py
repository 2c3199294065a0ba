"""`cmake --install` puts the package where Debian's Python finds it under the prefix
(lib/python3/dist-packages/anglegw), and it works from there alone."""

import shutil
import subprocess
import sys

from conftest import BUILD_DIR


def test_cmake_install_puts_a_working_package_in_dist_packages(tmp_path):
    cmake = shutil.which("cmake")
    assert cmake, "cmake is not installed"
    subprocess.run([cmake, "--install", str(BUILD_DIR), "--prefix", str(tmp_path / "usr"), "--component", "python"],
                   check=True, capture_output=True)
    package = tmp_path / "usr" / "lib" / "python3" / "dist-packages" / "anglegw"
    names = sorted(p.name for p in package.iterdir())
    assert any(n.startswith("_core.") and n.endswith(".so") for n in names), names
    assert {"__init__.py", "batch.py"} <= set(names)
    code = ("import anglegw, anglegw.batch; "
            "assert anglegw.__file__.startswith(%r); "
            "print(len(anglegw.Database.load().messages))" % str(package))
    run = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,
                         env={"PYTHONPATH": str(package.parent), "PATH": "/usr/bin:/bin"})
    assert run.returncode == 0, run.stderr
    assert int(run.stdout) == 14
