"""The NEAT driving paper's claim on drivelab: generations to the first full lap, default vs purge vs no-purge.

    python docs/neat_table.py runs/neat            # runs what is missing (5 seeds x 3 schemes), prints the table
    python docs/neat_table.py runs/neat --table    # only prints the table (exit 1 if a run is missing)

Each run: ``drivelab train neat --reproduction R --pop 50 --generations 10 --seed S``
(ninety/train, one 1,500-step episode per generation, reward ``checkpoints``); after every
generation its best genome drives the 20 held-out ``seed003`` tracks (1 lap or 3,000
steps, ending on wall contact). "First lap": the first generation (0-based) whose best
genome laps a held-out track without wall contact; "train lap": any genome laps its
training track. Runs that never lap count as "never" and are left out of the mean.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

SCHEMES = ("default", "purge", "nopurge")
SEEDS = (0, 1, 2, 3, 4)


def run(root: Path) -> None:
    for scheme in SCHEMES:
        for seed in SEEDS:
            out = root / f"{scheme}_s{seed}"
            if (out / "result.json").exists():
                continue
            args = ["train", "neat", "--reproduction", scheme, "--pop", "50", "--generations", "10",
                    "--seed", str(seed), "--out", str(out)]
            print("$ drivelab " + " ".join(args), flush=True)
            subprocess.run([sys.executable, "-m", "drivelab.cli", *args], check=True)


def _gens(values) -> str:
    hit = [v for v in values if v is not None]
    if not hit:
        return f"never (0 of {len(values)})"
    s = f"{np.mean(hit):.1f} +- {np.std(hit):.1f}" if len(hit) > 1 else f"{hit[0]:.0f}"
    return s + f" ({len(hit)} of {len(values)} runs)"


def table(root: Path) -> str:
    lines = ["| reproduction | runs | generations to a held-out lap | generations to a training lap | "
             "held-out tracks lapped by the final best | seed003 MLHP | best fitness | s per run |",
             "|---|---:|---|---|---:|---:|---:|---:|"]
    for scheme in SCHEMES:
        rs = [json.loads(p.read_text()) for s in SEEDS if (p := root / f"{scheme}_s{s}" / "result.json").exists()]
        if not rs:
            continue
        rows = [[json.loads(x) for x in (root / f"{scheme}_s{s}" / "metrics.jsonl").read_text().splitlines()]
                for s in SEEDS if (root / f"{scheme}_s{s}" / "result.json").exists()]
        final = [r[-1]["heldout_laps"] for r in rows]
        ev = [r["eval"]["seed003"]["summary"] for r in rs]
        lines.append(f"| {scheme} | {len(rs)} | {_gens([r['first_heldout_lap_generation'] for r in rs])} | "
                     f"{_gens([r['first_train_lap_generation'] for r in rs])} | "
                     f"{np.mean(final):.0%} +- {np.std(final):.0%} | {np.mean([e['mlhp_mean'] for e in ev]):.3f} | "
                     f"{np.mean([r['best_fitness'] for r in rs]):.1f} | {np.mean([r['wall_s'] for r in rs]):.0f} |")
    return "\n".join(lines)


if __name__ == "__main__":
    root = Path(sys.argv[1] if len(sys.argv) > 1 else "runs/neat")
    if "--table" not in sys.argv:
        root.mkdir(parents=True, exist_ok=True)
        run(root)
    print(table(root))
    missing = [f"{scheme}_s{seed}" for scheme in SCHEMES for seed in SEEDS
               if not (root / f"{scheme}_s{seed}" / "result.json").exists()]
    if missing:  # a partial table is printed, but a rebuild of the results page keeps the published one
        sys.exit(f"{root}: {len(missing)} of {len(SCHEMES) * len(SEEDS)} runs have no result yet, e.g. {missing[0]}")
