"""The benchmarks run (their figures are not asserted: timing is never tested)."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_bench_population_runs_and_its_simulation_floor_drives_the_same_frames(tmp_path):
    out = tmp_path / "pop.json"
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_population.py"), "--quick", "--pop", "4",
                           "--steps", "8", "--json-out", str(out)], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr  # it asserts that the replay drove the rollout's frames
    row = json.loads(out.read_text())["chunks"]["8"]
    assert 0 < row["frames"] <= 4 * 8 and row["rows_computed"] >= row["frames"]
    assert row["serial_bound"] < min(row["simulation"], row["inference"])
    assert "serial bound" in proc.stdout
