"""Whether a behavior-cloning network's batch-norm running statistics are what fails it.

    python docs/bn_statistics.py RUN [--data=DIR] [--test-data=DIR] [--rows=96] [--train-rows=512]

For the run's last epoch (its checkpoint) and its kept epoch, the steering MAE on random rows
(96) of the run's test drive, three ways: in evaluation mode with the running statistics
training left (what the run's validation, test and drive use), in training mode (each batch of
32 normalised by its own statistics), and in evaluation mode after the statistics are computed
again for those weights on random rows (512) of the training recording (centre camera, no
augmentation: a plain average over batches of 64, "precise BN"). A network that validates far
worse than it trains, as DenseNet-BC does in the seed000 study, is failed by its statistics
where the first figure is far above the other two. ``--data`` and ``--test-data`` replace the
recordings the run's config.yaml names (a run folder moved from the machine it ran on);
``--rows`` and ``--train-rows`` the two row counts.
The run folder needs its ``checkpoints/`` (not kept in ``results/``: rerun the study).
"""

from __future__ import annotations

import pickle
import sys
from pathlib import Path

import numpy as np
import torch

from drivelab import learn
from drivelab.data.dataset import DecodedCache, DrivingDataset
from drivelab.learn.bc import MODEL_INPUTS, _batches, read_datasets, recorded_jpeg_quality
from drivelab.models import build_model


def rows(config, paths: list[str], n: int, seed: int) -> DrivingDataset:
    """``n`` random rows (seeded) of the recordings' centre camera, as the run preprocessed them."""
    pre = config.preprocess(recorded_jpeg_quality(paths))
    data = read_datasets(paths)
    cache = DecodedCache(data, ["center"], pre, str(Path(paths[0]) / ".drivelab_cache"))
    chosen = np.random.default_rng(seed).choice(len(data.steering), n, replace=False)
    return DrivingDataset(data, pre, ["center"], cache, targets=config.targets, rows=chosen,
                          inputs=MODEL_INPUTS.get(config.model.name, "image"))


def mae(model, ds, mode: str) -> float:
    getattr(model, mode)()
    with torch.no_grad():
        out = [(model(*x).numpy(), y.numpy()) for x, y in _batches(ds, np.arange(len(ds)), 32)]
    return float(np.mean(np.abs(np.concatenate([p for p, _ in out])[:, 0] - np.concatenate([t for _, t in out])[:, 0])))


def recompute_statistics(model, ds) -> None:
    for m in model.modules():
        if isinstance(m, torch.nn.modules.batchnorm._BatchNorm):
            m.reset_running_stats()
            m.momentum = None  # a plain average over the batches
    model.train()
    with torch.no_grad():
        for x, _ in _batches(ds, np.arange(len(ds)), 64):
            model(*x)


def main(argv: list[str]) -> int:
    args = [a for a in argv if not a.startswith("--")]
    options = dict(a[2:].split("=", 1) for a in argv if a.startswith("--") and "=" in a)
    if len(args) != 1:
        raise SystemExit(__doc__)
    run = Path(args[0])
    if not (run / "checkpoints" / "last.pkl").is_file():
        raise SystemExit(f"{run}: no checkpoints/last.pkl (a finished run's folder as it trained, not results/'s copy)")
    torch.set_num_threads(1)
    config = learn.make_config("bc", resume_from=run)
    data = [options["data"]] if "data" in options else list(config.data)
    test_data = [options["test-data"]] if "test-data" in options else list(config.test_data)
    if not test_data:
        raise SystemExit(f"{run}: the run has no test_data; name one with --test-data=DIR")
    with open(run / "checkpoints" / "last.pkl", "rb") as f:
        ck = pickle.load(f)
    n_test, n_train = int(options.get("rows", 96)), int(options.get("train-rows", 512))
    test, train = rows(config, test_data, n_test, 0), rows(config, data, n_train, 1)
    model = build_model(config.model_spec())
    print(f"| weights (MAE on {n_test} test rows) | running statistics (eval mode) | batch statistics (train mode) | "
          f"statistics recomputed on {n_train} training rows |")
    print("|---|---:|---:|---:|")
    for name, state in ((f"last epoch ({ck['epoch']})", ck["model"]), ("kept epoch", ck["best_state"])):
        model.load_state_dict(state)
        running, batch = mae(model, test, "eval"), mae(model, test, "train")
        model.load_state_dict(state)  # train mode moved the running statistics
        recompute_statistics(model, train)
        print(f"| {name} | {running:.3f} | {batch:.3f} | {mae(model, test, 'eval'):.3f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
