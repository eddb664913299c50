"""Calibration of the RC-car thesis suite (a benchmark of the suite, not of speed).

    python benchmarks/bench_seed002_calibration.py [--json-out FILE]

``seed002-laps`` (version 2: rc realism, perturbed starts) should tell drivers apart:
the pure-pursuit expert should need at most 0.1 interventions per lap, and a
deliberately weak driver more than 1. The weak driver is PilotNet trained for 5 epochs
on one lap of the human-like demonstrator (centre camera only, no recovery data; a
second lap validates), recorded under ``--realism rc``. Everything is made in a
temporary folder with fixed seeds; it takes a few minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json-out", default=None)
    args = ap.parse_args()

    from drivelab import learn
    from drivelab.data.record import record
    from drivelab.drivers.experts import HumanLike, PurePursuit
    from drivelab.eval.evaluate import evaluate
    from drivelab.eval.suites import get_suite

    suite = get_suite("seed002-laps")
    t0 = time.perf_counter()
    expert = evaluate(PurePursuit(), suite).summary
    print(f"expert: {expert['interventions_per_lap']:.2f} interventions per lap "
          f"({expert['interventions']} in 25 laps), MLHP {expert['mlhp_mean']:.3f}  [{time.perf_counter() - t0:.0f} s]")
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "weak"
        rows = record(HumanLike(seed=1), data, style="circuit", laps=2, seed=1, realism="rc")["rows"]
        config = learn.make_config("bc", data=[str(data)], cameras=["center"], epochs=5, val_fraction=0.5,
                                   eval_suites=["seed002-laps"], eval_videos=False, seed=0)
        res = learn.run(config, Path(tmp) / "run", log=lambda m: print("  " + m)).result
    weak = res["eval"]["seed002-laps"]["summary"]
    print(f"weak PilotNet ({rows} rows of human-like demonstrations, one lap to train on): "
          f"{weak['interventions_per_lap']:.2f} interventions per lap ({weak['interventions']} in 25 laps), "
          f"MLHP {weak['mlhp_mean']:.3f}, val MAE {res['offline']['mae']:.3f}  [{time.perf_counter() - t0:.0f} s]")
    ok = expert["interventions_per_lap"] <= 0.1 and weak["interventions_per_lap"] > 1.0
    print(f"spread: expert <= 0.1 and weak > 1 interventions per lap: {'met' if ok else 'NOT met'}")
    if args.json_out:
        Path(args.json_out).write_text(json.dumps({"expert": expert, "weak": weak, "weak_offline": res["offline"],
                                                   "met": ok}, indent=2) + "\n")


if __name__ == "__main__":
    main()
