"""The RC-car thesis's Tables 1 and 2 on the rc profile, from human-like demonstrations.

    python docs/seed002_tables.py runs/seed002          # runs what is missing, then prints the table
    python docs/seed002_tables.py runs/seed002 --table  # only prints the table (exit 1 if a run is missing)

Every step is a drivelab command (printed before it runs) and is skipped when its output
exists, so an interrupted run picks up where it stopped:

1. data: 10 laps of the human-like demonstrator on 10 ``circuit/train`` tracks under
   ``--realism rc``, centre camera, every 2nd step (10 Hz); the calibration's weak set is
   2 laps (one to train on, one to validate);
2. a ResNet-50 backbone pretrained here on lane-geometry regression (``pretrain-backbone``,
   10 minutes), since ImageNet weights cannot be fetched;
3. behavior cloning runs, each evaluated on ``seed002-laps`` (version 2).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from drivelab.learn.bc import selection_metrics
from drivelab.study.stats import runs_text

DRIVELAB = [sys.executable, "-m", "drivelab.cli"]
COMMON = ["--set", "cameras=[center]", "--set", "eval_suites=[seed002-laps]", "--no-eval-videos"]
# name -> (data, extra flags, seeds)
RUNS = {
    "weak": ("weak2", ["--set", "epochs=5", "--set", "val_fraction=0.5"], [0]),
    "pilotnet": ("human10", ["--set", "epochs=6"], [0, 1, 2]),
    "cnn_mlp": ("human10", ["--model", "cnn_mlp", "--targets", "steering_throttle", "--set", "epochs=6"], [0]),
    "memory_2x2": ("human10", ["--memory", "2,2", "--set", "epochs=6"], [0]),
    # ResNet-50 costs 4x PilotNet's compute per pixel-row: on 2 cores it sees half-size frames
    # (33x200 -> 33x100) and trains 2 epochs, or its closed-loop evaluation alone takes over an hour
    "resnet50_frozen": ("human10", ["--model", "resnet50_frozen", "--backbone-weights", "{root}/backbone.pth",
                                    "--set", "epochs=2", "--set", "input_shape=[33,100]"], [0]),
}
TITLES = {
    "weak": "PilotNet, 1 lap (calibration's weak driver)",
    "pilotnet": "PilotNet (steering; speed controller)",
    "cnn_mlp": "CNN+MLP (steering + throttle, previous action in)",
    "memory_2x2": "PilotNet + memory (2 frames, 2 rows apart)",
    "resnet50_frozen": "frozen ResNet-50 (pretrained here) + FC head, 33x100 input",
}


def sh(args: list[str]) -> None:
    print("$ drivelab " + " ".join(args[len(DRIVELAB):]), flush=True)
    subprocess.run(args, check=True)


def prepare(root: Path) -> None:
    record = [*DRIVELAB, "record", "expert", "--demonstrator", "human-like", "--realism", "rc", "--style", "circuit",
              "--every", "2"]
    if not (root / "human10" / "driving_log.csv").exists():
        sh([*record, "--laps", "10", "--seed", "0", "--out", str(root / "human10")])
    if not (root / "weak2" / "driving_log.csv").exists():
        sh([*record, "--laps", "2", "--seed", "1", "--every", "1", "--out", str(root / "weak2")])
    if not (root / "backbone.pth").exists():
        sh([*DRIVELAB, "pretrain-backbone", str(root / "backbone.pth"), "--minutes", "10", "--seed", "0"])


def train(root: Path) -> None:
    for name, (data, flags, seeds) in RUNS.items():
        for seed in seeds:
            out = root / f"{name}_s{seed}"
            if (out / "result.json").exists():
                continue
            resume = ["--resume"] if (out / "config.yaml").exists() else []
            sh([*DRIVELAB, "train", "bc", "--data", str(root / data), *[f.format(root=root) for f in flags],
                *COMMON, "--seed", str(seed), "--out", str(out), *resume])


def ms(xs, fmt="{:.2f}") -> str:
    # the studies' cell: mean +- sample std from 3 runs, the runs themselves below that
    return runs_text(xs, fmt, count=False)


def table(root: Path) -> str:
    lines = ["| model | seeds | epochs | train s | val MAE | acc +-0.1 | interventions / lap | MLHP | lap time s | autonomy |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for name, (_, _, seeds) in RUNS.items():
        rs = [json.loads(p.read_text()) for s in seeds if (p := root / f"{name}_s{s}" / "result.json").exists()]
        if not rs:
            continue
        ev = [r["eval"]["seed002-laps"]["summary"] for r in rs]
        val = [selection_metrics(r) for r in rs]
        laps = sum(e["interventions"] for e in ev)
        lines.append(
            f"| {TITLES[name]} | {len(rs)} | {ms([r['epochs'] for r in rs], '{:.0f}')} | "
            f"{ms([r['train_s'] for r in rs], '{:.0f}')} | {ms([v['mae'] for v in val], '{:.3f}')} | "
            f"{ms([v['acc_0.1'] for v in val])} | {ms([e['interventions_per_lap'] for e in ev])} "
            f"({laps} in {25 * len(rs)} laps) | {ms([e['mlhp_mean'] for e in ev], '{:.3f}')} | "
            f"{ms([e['lap_time_mean'] for e in ev], '{:.1f}')} | {ms([e['autonomy'] for e in ev])} |")
    return "\n".join(lines)


if __name__ == "__main__":
    root = Path(sys.argv[1] if len(sys.argv) > 1 else "runs/seed002")
    if "--table" not in sys.argv:
        root.mkdir(parents=True, exist_ok=True)
        prepare(root)
        train(root)
    print(table(root))
    missing = [f"{name}_s{seed}" for name, (_, _, seeds) in RUNS.items() for seed in seeds
               if not (root / f"{name}_s{seed}" / "result.json").exists()]
    if missing:  # a partial table is printed, but a rebuild of the results page keeps the published one
        sys.exit(f"{root}: {len(missing)} runs have no result yet, e.g. {missing[0]}")
