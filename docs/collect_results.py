"""Tables for docs/results.md from training runs' --json outputs.

    python docs/collect_results.py runs/             # every table
    python docs/collect_results.py runs/ ddqn        # one: rays | ddqn | seed001 | bc

Reads ``rays_*.json`` (neuroevolution, preset rays), ``ddqn/rays_*.json`` (Double DQN,
preset rays), ``seed001_*.json`` and ``bc/*.json`` (each a run's result.json, what
``drivelab train ... --json`` prints) and prints markdown tables; means +- std over seeds
where there are several. A table with no runs on this machine is an error.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from drivelab.eval.report import pct
from drivelab.learn.bc import selection_metrics
from drivelab.study.stats import runs_text


def load(pattern: str, root: Path) -> dict[str, dict]:
    out = {}
    for p in sorted(root.glob(pattern)):
        try:
            out[p.stem] = json.loads(p.read_text())
        except (json.JSONDecodeError, OSError):
            pass
    if not out:
        raise SystemExit(f"{root}: no {pattern} here (the runs of this table are not on this machine)")
    return out


def mean_std(xs, fmt="{:.2f}"):
    # the studies' cell: mean +- sample std from 3 runs, the runs themselves below that
    return runs_text(xs, fmt, count=False)


def summary(r: dict, suite: str) -> dict:
    """The evaluation summary of one suite in a result.json (``{}`` if not evaluated)."""
    return r["eval"].get(suite, {}).get("summary", {})


def rays(root: Path, pattern: str = "rays_*.json", run_dir=lambda root, stem: root / "rays" / stem.removeprefix("rays_")) -> None:
    """One row per run of the rays preset; ``run_dir`` finds a result's run folder (its episodes)."""
    runs = load(pattern, root)
    wall = any("wall_s" in r for r in runs.values())
    print("| method | seed | steps | train s |" + (" wall s |" if wall else "") +
          " road/test MLHP | finished, 0 interventions | interventions | seed001 MLHP | seed001 Eval |")
    print("|---|---:|---:|---:|" + ("---:|" if wall else "") + "---:|---:|---:|---:|---:|")
    for name, r in runs.items():
        t, s1 = summary(r, "road/test"), summary(r, "seed001")
        clean = _clean_episodes(run_dir(root, name) / "eval" / "road_test" / "results.json")
        print(f"| {r['method']} | {r['seed']} | {r['steps']:,} | {r['train_s']:.0f} | " +
              (f"{r.get('wall_s', 0):.0f} | " if wall else "") + f"{pct(t['mlhp_mean'])} | "
              f"{clean}/20 | {t['interventions']} | {pct(s1.get('mlhp_mean'))} | {s1.get('eval_mean', 0):.1f} |")


def ddqn(root: Path) -> None:
    rays(root / "ddqn", "rays_*.json", lambda root, stem: root / stem)


def _clean_episodes(path: Path) -> str:
    try:
        eps = json.loads(path.read_text())["episodes"]
    except (OSError, json.JSONDecodeError, KeyError):
        return "?"
    return str(sum(1 for e in eps if e["finished"] and e["interventions"] == 0))


def seed001(root: Path) -> None:
    runs = load("seed001_*.json", root)
    print("| method | reward | steps | generations | train s | Avg MLHP | Best MLHP | Avg Eval | Best Eval | road/test MLHP | road/test interv./km |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, r in runs.items():
        s, t = summary(r, "seed001"), summary(r, "road/test")
        reward = {"cte": "Eq. 1 (cte)", "cte_delta": "Eq. 2 (cte_delta)"}.get(r["reward"], r["reward"])
        print(f"| {r['method']} | {reward} | {r['steps']:,} | {r['generations']} | {r['train_s']:.0f} | "
              f"{pct(s['mlhp_mean'])} | {pct(s['mlhp_best'])} | {s['eval_mean']:.1f} | {s['eval_best']:.1f} | "
              f"{pct(t.get('mlhp_mean'))} | {t.get('interventions_per_km') or 0:.1f} |")


def bc(root: Path) -> None:
    runs = load("bc/*.json", root)
    runs = {k: v for k, v in runs.items() if "model" in v}
    groups: dict[str, list[dict]] = {}
    for name, r in runs.items():
        groups.setdefault(name.rsplit("-", 1)[0], []).append(r)
    print("| model | seeds | epochs | train min | val MAE | balanced MAE | acc 0.1 | seed002-laps interv./lap | MLHP | lap time s | circuit/val MLHP |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, rs in groups.items():
        laps = [summary(r, "seed002-laps") for r in rs]
        val = [summary(r, "circuit/val") for r in rs]
        chose = [selection_metrics(r) for r in rs]
        print(f"| {name} | {len(rs)} | {rs[0]['epochs']} | {mean_std([r['train_s'] / 60 for r in rs], '{:.1f}')} | "
              f"{mean_std([v['mae'] for v in chose], '{:.3f}')} | "
              f"{mean_std([v['balanced_mae'] for v in chose], '{:.3f}')} | "
              f"{mean_std([v['acc_0.1'] for v in chose], '{:.2f}')} | "
              f"{mean_std([s['interventions_per_lap'] for s in laps])} | "
              f"{mean_std([s['mlhp_mean'] for s in laps], '{:.3f}')} | "
              f"{mean_std([s['lap_time_mean'] for s in laps], '{:.1f}')} | "
              f"{mean_std([s.get('mlhp_mean') for s in val], '{:.3f}')} |")


if __name__ == "__main__":
    root = Path(sys.argv[1] if len(sys.argv) > 1 else "runs")
    tables = {"rays": rays, "ddqn": ddqn, "seed001": seed001, "bc": bc}
    if len(sys.argv) > 2:
        tables[sys.argv[2]](root)
    else:
        for title, fn in tables.items():
            print(f"\n### {title}\n")
            fn(root)
