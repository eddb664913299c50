import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

# Under pytest-xdist each worker (and the commands it starts) keeps its own numba cache:
# two processes compiling two signatures of one kernel into a shared cache can write each
# other's file under their own index entry. Set before anything imports numba.
if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ.setdefault("NUMBA_CACHE_DIR", str(Path(__file__).resolve().parent.parent / ".pytest_cache" / "numba"
                                                 / os.environ["PYTEST_XDIST_WORKER"]))


@pytest.fixture(autouse=True, scope="session")
def _own_raster_cache(tmp_path_factory):
    """The tests start from an empty on-disk raster cache of their own (subprocesses too)."""
    os.environ["DRIVELAB_CACHE_DIR"] = str(tmp_path_factory.mktemp("raster_cache"))
    yield


def write_csv(path, pts, header=True):
    lines = (["x,y"] if header else []) + [f"{x:.6f},{y:.6f}" for x, y in pts]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture
def circle_csv(tmp_path):
    """A counter-clockwise circle of radius 50 m starting at angle 0."""
    th = np.linspace(0, 2 * math.pi, 720, endpoint=False)
    return write_csv(tmp_path / "circle.csv", np.stack([50 * np.cos(th), 50 * np.sin(th)], axis=1))


@pytest.fixture
def straight_csv(tmp_path):
    """An open straight road along +x, 300 m long."""
    xs = np.linspace(0, 300, 31)
    return write_csv(tmp_path / "straight.csv", np.stack([xs, np.zeros_like(xs)], axis=1))


def without_timings(rows):
    """Metrics rows without their wall-clock fields (elapsed_s, steps_per_s): what two equal runs share."""
    return [{k: v for k, v in r.items() if k not in ("elapsed_s", "steps_per_s")} for r in rows]


def cli(*args, check=True, process=False):
    """Run the drivelab command: in this process by default (the CLI's own parsing, exit
    codes and output, stdout and stderr apart, without a new interpreter's 5 s of imports),
    or with ``process=True`` as a user does, a real ``python -m drivelab.cli``."""
    # no wall-clock limit: on a busy machine a command is slow, not wrong (CI bounds the whole run)
    if process:
        proc = subprocess.run([sys.executable, "-m", "drivelab.cli", *args], capture_output=True, text=True)
    else:
        import traceback

        from typer.testing import CliRunner

        from drivelab.cli import app

        result = CliRunner().invoke(app, [str(a) for a in args])
        stderr = result.stderr
        if result.exception is not None and not isinstance(result.exception, SystemExit):
            stderr += "".join(traceback.format_exception(result.exception))  # what python would print
        proc = subprocess.CompletedProcess(["drivelab", *args], result.exit_code, result.stdout, stderr)
    if check:
        assert proc.returncode == 0, proc.stderr
    return proc
