"""AGBC fitness evaluation: genomes per hour on the process pool against one at a time.

    python benchmarks/bench_agbc.py [DATA_DIR] [--genomes 6] [--rows 600] [--json-out FILE]

Without DATA_DIR it first records 4 expert laps on circuit/train (160x320, 10 Hz) into a
temporary folder.

The same ``--genomes`` random genomes of AGBC's space (seed 0, 33x100 input), each given
the proxy training of ``drivelab train agbc`` (1 epoch on ``--rows`` training rows, scored
on the held-out drives), first one at a time in this process (torch on every core), then
on the ``pool`` backend (one worker per core, one thread each). Both must give the same
fitness for every genome; the ratio is pool / one-at-a-time genomes per hour. Then the
cache: the same genomes again cost nothing (the hit rate a resumed or repeated search sees).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("data", nargs="?")
    ap.add_argument("--genomes", type=int, default=6)
    ap.add_argument("--rows", type=int, default=600)
    ap.add_argument("--json-out")
    args = ap.parse_args()

    import torch

    from drivelab import learn
    from drivelab.data import read_datasets
    from drivelab.data.dataset import DecodedCache
    from drivelab.drivers.preprocess import Preprocess
    from drivelab.learn import agbc, bc
    from drivelab.parallel.tasks import map_tasks

    if args.data is None:
        import tempfile

        from drivelab.data.record import record
        from drivelab.drivers import PurePursuit

        args.data = str(Path(tempfile.mkdtemp()) / "expert4")
        record(PurePursuit("continuous"), args.data, style="circuit", laps=4, every=2, seed=0)
    config = learn.make_config("agbc", data=[args.data], input_shape=[33, 100], proxy_epochs=1, proxy_rows=args.rows)
    data = read_datasets(config.data)
    train_rows, val_rows = bc.split_by_drive(data.drives, config.val_fraction, 0)
    cache_dir = str(Path(args.data) / ".drivelab_cache")
    jpeg = bc._jpeg_quality(config.data)
    DecodedCache(data, ["center"], Preprocess(70, 25, (33, 100), jpeg), cache_dir)
    rng = np.random.default_rng(0)
    rec, fp = agbc.recipe(config), agbc.data_fingerprint(config.data)
    names = ["-".join(agbc.random_genome(config, rng)) for _ in range(args.genomes)]
    tasks = [{"recipe": rec, "data": config.data, "jpeg_quality": jpeg, "cache_dir": cache_dir,
              "train_rows": np.sort(train_rows[:args.rows]).tolist(), "val_rows": val_rows[:400].tolist(),
              "device": "cpu", "genome": n, "key": agbc.cache_key(n, rec, fp)} for n in names]
    torch.set_num_threads(os.cpu_count() or 1)
    t0 = time.perf_counter()
    one = [agbc.proxy_fitness(t) for t in tasks]
    t_one = time.perf_counter() - t0
    t0 = time.perf_counter()
    pooled = map_tasks(agbc.proxy_fitness, tasks, "pool", workers=os.cpu_count(), threads=1)
    t_pool = time.perf_counter() - t0
    diff = max(abs(a["mae"] - b["mae"]) for a, b in zip(one, pooled))
    cache = agbc.FitnessCache(Path(cache_dir) / "bench_agbc_cache.jsonl")
    for entry in pooled:
        cache.add(entry)
    hits = sum(cache.get(t["key"]) is not None for t in tasks)
    out = {"genomes": args.genomes, "one_at_a_time_per_hour": round(3600 * args.genomes / t_one, 1),
           "pool_per_hour": round(3600 * args.genomes / t_pool, 1), "ratio": round(t_one / t_pool, 2),
           "max_mae_difference": diff, "cache_hit_rate_second_pass": hits / len(tasks),
           "cpus": os.cpu_count(), "genomes_evaluated": names}
    print(f"AGBC proxy fitness, {args.genomes} genomes: one at a time {out['one_at_a_time_per_hour']:.0f}/h, "
          f"pool ({os.cpu_count()} workers) {out['pool_per_hour']:.0f}/h: {out['ratio']:.2f}x; "
          f"fitness difference {diff:.2g}; second pass from the cache: {hits}/{len(tasks)}")
    (Path(cache_dir) / "bench_agbc_cache.jsonl").unlink()
    if args.json_out:
        Path(args.json_out).write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
