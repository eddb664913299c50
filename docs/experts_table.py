"""The programmed experts on every suite (the first tables of docs/results.md).

    python docs/experts_table.py runs/experts          # evaluates what is missing, prints the tables
    python docs/experts_table.py runs/experts --table  # only prints the tables
    python docs/experts_table.py runs/experts --table --only=v2   # the RC-car thesis v2 table alone

Each cell is ``drivelab eval DRIVER --suite SUITE --json`` (seed 0), kept as
``DRIVER_SUITE.json``; an evaluation that exists is not run again.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from drivelab.eval.report import num, pct

DRIVELAB = [sys.executable, "-m", "drivelab.cli"]
DRIVERS = ("expert", "stanley")
SUITES_V1 = ("road/val", "road/test", "circuit/val", "circuit/test", "ninety/val", "ninety/test", "seed001",
             "seed002-laps@1", "seed002-endurance@1", "seed003")
SUITES_V2 = ("seed002-laps", "seed002-endurance")


def path(root: Path, driver: str, suite: str) -> Path:
    return root / f"{driver}_{suite.replace('/', '_').replace('@', '_v')}.json"


def evaluate(root: Path) -> None:
    root.mkdir(parents=True, exist_ok=True)
    for driver in DRIVERS:
        for suite in SUITES_V1 + SUITES_V2:
            out = path(root, driver, suite)
            if out.exists():
                continue
            print(f"$ drivelab eval {driver} --suite {suite} --json", flush=True)
            p = subprocess.run([*DRIVELAB, "eval", driver, "--suite", suite, "--json"], capture_output=True, text=True)
            if p.returncode != 0:
                raise SystemExit(f"drivelab eval {driver} --suite {suite} failed: "
                                 f"{(p.stderr.strip().splitlines() or ['no output'])[-1]}")
            text = p.stdout
            json.loads(text)  # a cut-off output is never kept
            out.with_suffix(".tmp").write_text(text)
            os.replace(out.with_suffix(".tmp"), out)


def table(root: Path, suites: tuple[str, ...], last: tuple[str, str]) -> str:
    """One row per driver and suite; ``last`` is the (summary key, label) of the extra column."""
    key, label = last
    lines = [f"| driver | suite | Avg MLHP | Best MLHP | Avg Eval | laps | interv./lap | {label} | autonomy | crash |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for driver in DRIVERS:
        for suite in suites:
            p = path(root, driver, suite)
            if not p.exists():
                continue
            s = json.loads(p.read_text())["summary"]
            lines.append(f"| {driver} | {suite} | {pct(s['mlhp_mean'])} | {pct(s['mlhp_best'])} | "
                         f"{num(s['eval_mean'], '{:.2f}')} | {num(s['laps_mean'], '{:.2f}')} | "
                         f"{num(s['interventions_per_lap'], '{:.2f}')} | {num(s[key], '{:.2f}')} | "
                         f"{pct(s['autonomy'])} | {pct(s['crash_rate'])} |")
    if len(lines) == 2:
        raise SystemExit(f"{root}: no evaluations yet (run without --table)")
    return "\n".join(lines)


if __name__ == "__main__":
    root = Path(sys.argv[1])
    if "--table" not in sys.argv:
        evaluate(root)
    only = next((a.split("=", 1)[1] for a in sys.argv if a.startswith("--only=")), "v1,v2").split(",")
    parts = {"v1": table(root, SUITES_V1, ("interventions_per_km", "interv./km")) if "v1" in only else None,
             "v2": table(root, SUITES_V2, ("interventions_per_5min", "interv./5 min")) if "v2" in only else None}
    print("\n\n".join(t for t in parts.values() if t))
