"""Behavior-cloning throughput: PilotNet training images/s and the decoded cache's speedup.

    python benchmarks/bench_bc.py [--quick] [--json-out FILE]

1. PilotNet (66x200x3, batch 128, Adam, MAE): training images/s on tensors alone, and
   through ``DrivingDataset`` with augmentation (what ``drivelab train bc`` does);
2. one epoch's input pipeline (N images, no augmentation): reading the decoded uint8
   memmap cache against decoding each JPEG and cropping/resizing it again - the peer
   being the usual per-epoch ``PIL.Image.open`` data loader. The ratio is printed.

A small expert recording (160x320 JPEG, 3 cameras) is made in a temporary folder first.
torch threads are the core count and printed.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import torch


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json-out", default=None)
    ap.add_argument("--device", default="auto", help="auto (CUDA when present) | cpu | cuda")
    args = ap.parse_args()
    torch.set_num_threads(os.cpu_count() or 1)

    from drivelab.data import read_udacity
    from drivelab.data.dataset import DecodedCache, DrivingDataset
    from drivelab.data.images import decode
    from drivelab.data.record import record
    from drivelab.data.transforms import Augment
    from drivelab.drivers import PurePursuit
    from drivelab.drivers.preprocess import Preprocess
    from drivelab.learn.bc import _batches
    from drivelab.models import build_model, resolve_device

    device = resolve_device(args.device)

    steps = 120 if args.quick else 300
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "rec"
        record(PurePursuit("continuous"), root, laps=2, cameras=("left", "center", "right"), max_steps=steps)
        log = read_udacity(root)
        pre = Preprocess()
        n_images = 3 * len(log)
        print(f"# {n_images} images (160x320 JPEG), torch {torch.__version__}, threads {torch.get_num_threads()}, "
              f"device {device}")

        model = build_model({"name": "pilotnet"}).to(device=device, memory_format=torch.channels_last)
        opt = torch.optim.Adam(model.parameters(), lr=3e-4, weight_decay=5e-4)
        loss_fn = torch.nn.L1Loss()

        def step(x, y):
            loss = loss_fn(model(*x), y)
            opt.zero_grad()
            loss.backward()
            opt.step()

        x = [torch.rand(128, 3, 66, 200, device=device).contiguous(memory_format=torch.channels_last)]
        y = torch.rand(128, 1, device=device)
        step(x, y)
        reps = 3 if args.quick else 8
        sync = torch.cuda.synchronize if device.type == "cuda" else (lambda: None)
        sync()
        t0 = time.perf_counter()
        for _ in range(reps):
            step(x, y)
        sync()
        tensors = 128 * reps / (time.perf_counter() - t0)

        t0 = time.perf_counter()
        cache = DecodedCache(log, ("center", "left", "right"), pre, Path(tmp) / "cache")
        build = time.perf_counter() - t0
        ds = DrivingDataset(log, pre, ("center", "left", "right"), cache, augment=Augment())
        order = np.random.default_rng(0).permutation(len(ds))[:128 * reps]
        t0, seen = time.perf_counter(), 0
        for xb, yb in _batches(ds, order, 128, device):
            step(xb, yb)
            seen += len(yb)
        sync()
        pipeline = seen / (time.perf_counter() - t0)

        paths = [p for c in ("center", "left", "right") for p in log.paths[c]]
        t0 = time.perf_counter()
        for p in paths:
            cache.get(p).astype(np.float32)
        from_cache = len(paths) / (time.perf_counter() - t0)
        t0 = time.perf_counter()
        for p in paths:
            pre(decode(p)).astype(np.float32)
        from_jpeg = len(paths) / (time.perf_counter() - t0)

    rows = [("PilotNet training, batch 128, tensors only", tensors),
            ("PilotNet training, batch 128, dataset + augmentation from the cache", pipeline),
            ("epoch input pipeline: decoded cache (memmap)", from_cache),
            ("epoch input pipeline: decode JPEG + crop + resize every epoch", from_jpeg)]
    print("| measure | images/s |\n|---|---:|")
    for name, v in rows:
        print(f"| {name} | {v:,.0f} |")
    print(f"\ncache build (once): {build:.1f} s for {n_images} images; "
          f"decoded cache / decoding every epoch: {from_cache / from_jpeg:.0f}x")
    if args.json_out:
        Path(args.json_out).write_text(json.dumps({k: v for k, v in rows} | {"cache_speedup": from_cache / from_jpeg,
                                                                               "cache_build_s": build}, indent=2))


if __name__ == "__main__":
    main()
