"""Behavior cloning from camera images (the AGBC paper's §4.2, the RC-car thesis's §3.1-3.4).

    log      <- recordings (Udacity layout or Donkey tubs), combined
    train/val <- split by drive (whole recordings/episodes), never by frame; val selects the epoch
    test     <- test_data: drives on tracks nothing else used, the reported offline metrics
    train    <- recovery sampling, then balancing (the AGBC paper flattening / the RC-car thesis upsampling)
    images   <- decoded once into a uint8 memmap cache (crop + resize done there)
    for each epoch:
        shuffle; augment (flip, brightness, shift, shadow, horizon); side cameras +- 0.2
        minimise MAE (or MSE) with Adam 3e-4 (or SGD + momentum), L2 5e-4
        validation loss and metrics; checkpoint; keep the best; stop early
    offline  <- the kept epoch on the test drives (selection_offline: the same on val, which chose it)
    driver.pt <- the best epoch's weights with the preprocessing (and JPEG quality)
    eval/     <- the closed-loop evaluation on circuit/val

Every epoch is a pure function of (seed, epoch): resume continues bit for bit, from the last
epoch or, within an epoch longer than ``checkpoint_minutes``, from the last step checkpointed
(the model, Adam's moments, the loss summed so far and the dropout generator).

DAgger and AGBC build on this module through its public pieces: :func:`split_by_drive`,
:func:`make_optimizer`, :func:`loss_function`, :func:`train_epoch`, :func:`predict`
(outputs and targets over a dataset) and :func:`recorded_jpeg_quality` (the quality a
recording was written with); nothing private is reached from outside.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Literal

import numpy as np
import torch
from pydantic import Field, model_validator

from ..data import read_datasets
from ..data.balance import drop_before_recovery, flatten, upsample
from ..data.dataset import DecodedCache, DrivingDataset
from ..data.transforms import Augment
from ..drivers.policy import TorchDriver
from ..drivers.preprocess import Preprocess
from ..eval.metrics import steering_metrics
from ..files import atomic_write
from ..models import build_model, count_parameters, resolve_device
from .base import Budget, LearnerConfig, Trained, begin
from .settings import ModelSpec, setting
from .rundir import RunDirError, SuiteNames

MODEL_INPUTS = {"cnn_mlp": "image_vector"}


class Config(LearnerConfig):
    """Every setting of a behavior-cloning run (``config.yaml`` holds exactly this)."""

    method: Literal["bc"] = "bc"
    data: list[str] = setting(help="recordings (Udacity layout or Donkey tubs); repeat for several", flag=True, repeat=True)
    model: ModelSpec = setting(ModelSpec(name="pilotnet"), "the network (models.MODELS: pilotnet, cnn_mlp, "
                               "resnet50_frozen, resnet, vgg, densenet_bc, agbc); its arguments: --set model.KEY=V",
                               flag=True)
    targets: Literal["steering", "steering_throttle"] = setting("steering", "what the network predicts", flag=True)
    cameras: list[str] = setting(["center", "left", "right"], "cameras to train on (comma list of center, left, "
                                                                           "right)", flag=True)
    side_correction: float = 0.2
    crop_top: int = 70
    crop_bottom: int = 25
    input_shape: list[int] = [66, 200]
    memory: list[int] = setting([1, 1], "n,m: n frames, m rows apart, stacked on channels (the RC-car thesis's §3.4)",
                                flag=True)
    augment: bool = setting(True, "augment the training images", flag=True)
    balance: Literal["none", "flatten", "upsample"] = setting("upsample", "steering balance of the training rows",
                                                              flag=True)
    recovery_drop: int = Field(0, ge=0, description="rows dropped before each recovery (the RC-car thesis's §3.1.7)")
    optimizer: Literal["adam", "sgd"] = setting("adam", "optimizer", flag=True)
    lr: float = setting(3e-4, "learning rate", flag=True, gt=0)
    momentum: float = 0.9
    weight_decay: float = setting(5e-4, "L2 on every layer (the RC-car thesis)", flag=True, ge=0)
    loss: Literal["mae", "mse"] = setting("mae", "training loss", flag=True)
    epochs: int = setting(10, "the budget: epochs to train (a resumed run may raise it)", flag=True, resumable=True, ge=1)
    checkpoint_minutes: float = setting(10.0, "a checkpoint within an epoch after this many minutes of training "
                                              "(besides the one after every epoch)", resumable=True, gt=0)
    batch_size: int = setting(128, "images per step", flag=True, ge=1)
    val_fraction: float = Field(0.2, gt=0, lt=1)
    val_drives: list[int] | None = Field(None, description="drive ids of the selection split (default: val_fraction "
                                                           "of the drives, drawn by the seed)")
    test_data: list[str] = setting([], "recordings on tracks never trained or selected on: the reported offline "
                                       "metrics (without it only the selection split's are given); repeat for several",
                                   flag=True, repeat=True)
    patience: int = setting(3, "epochs without a better validation loss before stopping", flag=True, ge=1)
    # seed: the common field (learn.base), checked there
    skip_bad: bool = setting(False, "skip malformed rows and missing images", flag=True)
    cache_dir: str | None = None
    eval_suites: SuiteNames = ["circuit/val"]


    throttle: Literal["controller", "model"] | None = None  # None: model if it predicts throttle
    backbone_weights: str | None = setting(None, "resnet50_frozen: a torchvision ResNet-50 state dict to freeze "
                                                 "(see pretrain-backbone)", flag=True)

    @model_validator(mode="before")
    @classmethod
    def _model_kwargs(cls, data):
        """Runs made before every method named its model one way wrote ``model: NAME`` and
        ``model_kwargs: {...}``; read as ``model: {name: NAME, ...}``."""
        if isinstance(data, dict) and "model_kwargs" in data:
            data = dict(data)
            kwargs = data.pop("model_kwargs") or {}
            data["model"] = {**ModelSpec.model_validate(data.get("model", "pilotnet")).model_dump(), **kwargs}
        return data

    def preprocess(self, jpeg_quality: int | None) -> Preprocess:
        return Preprocess(self.crop_top, self.crop_bottom, tuple(self.input_shape), jpeg_quality)

    def selection_rule(self) -> str:
        drives = (f"drives {', '.join(map(str, self.val_drives))}" if self.val_drives
                  else f"{self.val_fraction:.0%} of the drives, held out")
        return (f"the epoch with the lowest validation {self.loss.upper()} on {drives} (stopping after "
                f"{self.patience} epochs without a better one)")

    def model_spec(self) -> dict:
        n = self.memory[0]
        outputs = 1 if self.targets == "steering" else 2
        spec = self.model.spec(input_shape=list(self.input_shape), channels=3 * n, outputs=outputs)
        if self.backbone_weights:
            if self.model.name != "resnet50_frozen":
                raise ValueError(f"backbone_weights is for model resnet50_frozen, not {self.model.name!r}")
            spec["backbone_weights"] = self.backbone_weights
        return spec


def split_by_drive(drives: np.ndarray, fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Row indices (train, val): whole drives go to validation, about ``fraction`` of them."""
    unique = np.unique(drives)
    if len(unique) < 2:
        raise ValueError("a validation split by drive needs at least 2 drives (recordings or episodes); "
                         "record more laps or give several --data folders")
    rng = np.random.default_rng([seed, 7])
    n_val = max(1, int(round(fraction * len(unique))))
    val_drives = rng.permutation(unique)[:n_val]
    val = np.isin(drives, val_drives)
    return np.flatnonzero(~val), np.flatnonzero(val)


def recorded_jpeg_quality(data: list[str]) -> int | None:
    """The JPEG quality drivelab recorded with (from drivelab.json), else None."""
    for d in data:
        side = Path(d) / "drivelab.json"
        if side.is_file():
            q = json.loads(side.read_text()).get("jpeg_quality")
            if q:
                return int(q)
    return None


def _batches(ds, order, batch_size, device=None):
    """Batches of the dataset in ``order``, moved to ``device`` once per batch."""
    device = device or torch.device("cpu")
    for k in range(0, len(order), batch_size):
        items = [ds[int(i)] for i in order[k:k + batch_size]]
        # stacked by numpy for the reason the dataset scales in numpy (torch.stack waits on busy cores)
        inputs = [torch.from_numpy(np.stack([it[0][j].numpy() for it in items])) for j in range(len(items[0][0]))]
        # channels-last convolutions are about 1.5x faster on CPU (measured, PilotNet)
        inputs = [(x.contiguous(memory_format=torch.channels_last) if x.dim() == 4 else x)
                  .to(device, non_blocking=True) for x in inputs]
        yield inputs, torch.stack([it[1] for it in items]).to(device, non_blocking=True)


def make_optimizer(config: Config, model) -> torch.optim.Optimizer:
    if config.optimizer == "adam":
        return torch.optim.Adam(model.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    return torch.optim.SGD(model.parameters(), lr=config.lr, momentum=config.momentum, weight_decay=config.weight_decay)


def loss_function(config: Config):
    return torch.nn.L1Loss() if config.loss == "mae" else torch.nn.MSELoss()


def train_epoch(model, opt, loss_fn, ds, order, batch_size, device, on_batch=None, total: float = 0.0,
                seen: int = 0) -> tuple[float, int]:
    """One pass over ``ds`` in ``order`` from its ``seen``-th sample on (a pass resumed
    within the epoch carries its summed loss ``total``); returns (summed loss, samples
    seen). ``on_batch(seen, total)`` after every step."""
    model.train()
    for xb, yb in _batches(ds, order[seen:], batch_size, device):
        loss = loss_fn(model(*xb), yb)
        opt.zero_grad()
        loss.backward()
        opt.step()
        total += float(loss.detach()) * len(yb)
        seen += len(yb)
        if on_batch is not None:
            on_batch(seen, total)
    return total, seen


def predict(model, ds, device=None, batch_size=256) -> tuple[np.ndarray, np.ndarray]:
    """The model's outputs and the targets over a dataset, in its order (evaluation mode)."""
    model.eval()
    preds, trues = [], []
    with torch.no_grad():
        for inputs, y in _batches(ds, np.arange(len(ds)), batch_size, device):
            preds.append(model(*inputs).cpu().numpy())
            trues.append(y.cpu().numpy())
    return np.concatenate(preds), np.concatenate(trues)


def train(config: Config, run_dir, resume: bool, progress, log) -> Trained:
    """Train, checkpoint every epoch, keep the best epoch's driver."""
    device = resolve_device(config.device)
    ck = begin(run_dir, config, resume, covers=lambda row, ck: row["epoch"] <= ck["epoch"])
    torch.manual_seed(config.seed)
    data = read_datasets(config.data, skip_bad=config.skip_bad)
    if data.skipped:
        log(f"skipped {data.skipped} bad rows")
    cameras = [c for c in config.cameras if c in data.cameras]
    if "center" not in cameras:
        raise ValueError(f"the data has no center camera images (it has: {', '.join(data.cameras)})")
    pre = config.preprocess(recorded_jpeg_quality(config.data))
    if config.val_drives is not None:
        held = np.isin(data.drives, config.val_drives)
        if not held.any() or held.all():
            raise ValueError(f"val_drives {config.val_drives}: the data's drives are {sorted(set(data.drives.tolist()))}; "
                             "name some of them, not all")
        train_rows, val_rows = np.flatnonzero(~held), np.flatnonzero(held)
    else:
        train_rows, val_rows = split_by_drive(data.drives, config.val_fraction, config.seed)
    rng = np.random.default_rng([config.seed, 1])
    if config.recovery_drop:
        keep = drop_before_recovery(data.recovery, data.drives, config.recovery_drop)
        train_rows = train_rows[np.isin(train_rows, keep)]
    if config.balance == "flatten":
        train_rows = train_rows[flatten(data.steering[train_rows], rng)]
    elif config.balance == "upsample":
        train_rows = train_rows[upsample(data.steering[train_rows], rng)]
    cache_dir = config.cache_dir or str(Path(config.data[0]) / ".drivelab_cache")
    t0 = time.perf_counter()
    decoded = [0]

    def decoding(k):
        decoded[0] += k
        progress(decoded[0], None, "decoding images into the cache")

    cache = DecodedCache(data, cameras, pre, cache_dir, progress=decoding)
    decode_s = time.perf_counter() - t0
    inputs = MODEL_INPUTS.get(config.model.name, "image")
    augment = Augment() if config.augment else None
    train_ds = DrivingDataset(data, pre, cameras, cache, augment=augment, seed=config.seed, targets=config.targets,
                              side_correction=config.side_correction, memory=tuple(config.memory), rows=train_rows,
                              inputs=inputs)
    val_ds = DrivingDataset(data, pre, ["center"], cache, targets=config.targets, memory=tuple(config.memory),
                            rows=val_rows, inputs=inputs)
    spec = config.model_spec()
    model = build_model(spec).to(device=device, memory_format=torch.channels_last)
    opt = make_optimizer(config, model)
    loss_fn = loss_function(config)
    start, best, best_state, stale = 0, float("inf"), None, 0
    budget = Budget(config.budget_minutes, 0.0 if ck is None else ck["elapsed"])
    within = None  # a checkpoint taken within an epoch: where that epoch goes on from
    if ck is not None:
        model.load_state_dict(ck["model"])
        opt.load_state_dict(ck["optimizer"])
        start, best, best_state, stale = ck["epoch"], ck["best"], ck["best_state"], ck["stale"]
        within = ck.get("within_epoch")
    total_images = config.epochs * len(train_ds)
    last_ck = time.perf_counter()

    def checkpoint(epoch: int, **extra) -> None:
        nonlocal last_ck
        run_dir.save_checkpoint({"epoch": epoch, "model": _cpu(model.state_dict()), "optimizer": opt.state_dict(),
                                 "best": best, "best_state": best_state, "stale": stale, "elapsed": budget.now(),
                                 **extra})
        last_ck = time.perf_counter()

    # the kept epoch's offline metrics, where a run cut off in its evaluation measured them (a
    # large network's validation and test drives take many minutes on one core)
    measured = ck.get("offline_measured") if ck is not None else None
    epochs_done = start
    for epoch in range(start, config.epochs):
        if stale >= config.patience or budget.spent():
            break
        measured = None  # an epoch more: the kept one may change
        budget.lap()
        train_ds.set_epoch(epoch)
        order = np.random.default_rng([config.seed, 2, epoch]).permutation(len(train_ds))
        if within is not None:  # on from the step it was cut after, the dropout generator where it was
            torch.set_rng_state(within["torch_rng"])
            carried = (within["total"], within["seen"])
            within = None
        else:
            torch.manual_seed(config.seed * 1000 + epoch)  # dropout masks: a function of (seed, epoch)
            carried = (0.0, 0)

        def on_batch(seen: int, total: float, epoch: int = epoch) -> None:
            progress(epoch * len(train_ds) + seen, total_images, f"epoch {epoch + 1}/{config.epochs}")
            # a large network's epoch on one core can take an hour: keep the steps of a cut-off one
            if seen < len(train_ds) and time.perf_counter() - last_ck >= 60.0 * config.checkpoint_minutes:
                checkpoint(epoch, within_epoch={"seen": seen, "total": total, "torch_rng": torch.get_rng_state()})

        total, seen = train_epoch(model, opt, loss_fn, train_ds, order, config.batch_size, device, on_batch,
                                  total=carried[0], seen=carried[1])
        pred, true = predict(model, val_ds, device)
        val_loss = float(loss_fn(torch.from_numpy(pred), torch.from_numpy(true)))
        train_s = budget.stop()
        better = val_loss < best
        if better:
            best, stale = val_loss, 0
            best_state = {k: v.detach().to("cpu", copy=True).contiguous() for k, v in model.state_dict().items()}
        else:
            stale += 1
        row = {"epoch": epoch + 1, "train_loss": total / max(seen, 1), "val_loss": val_loss,
               "images_per_s": round((seen - carried[1]) / max(train_s, 1e-9), 1), "elapsed_s": round(budget.elapsed, 2),
               **{f"val_{k}": v for k, v in steering_metrics(pred[:, 0], true[:, 0]).items()}}
        run_dir.log(row)
        checkpoint(epoch + 1)
        epochs_done = epoch + 1
        log(f"epoch {epoch + 1}: train {row['train_loss']:.4f}  val {val_loss:.4f}  "
            f"val MAE {row['val_mae']:.4f}  {row['images_per_s']:.0f} images/s" + ("  (best)" if better else ""))
    if best_state is None:
        raise RunDirError(f"{run_dir.path}: no epoch finished")
    model.load_state_dict(best_state)
    if measured is not None and measured["test_data"] == list(config.test_data):
        selection_offline, offline = measured["selection"], measured["test"]
    else:
        pred, true = predict(model, val_ds, device)
        selection_offline = steering_metrics(pred[:, 0], true[:, 0])  # the data that chose the epoch
        offline = test_metrics(model, config, pre, inputs, device) if config.test_data else None
        cut = {} if within is None else {"within_epoch": within}  # a budget spent within an epoch: kept
        checkpoint(epochs_done, **cut, offline_measured={"selection": selection_offline, "test": offline,
                                                         "test_data": list(config.test_data)})
    atomic_write(run_dir.path / "offline.json", json.dumps({"test": offline, "selection": selection_offline},
                                                           indent=2) + "\n")
    throttle = config.throttle or ("model" if config.targets == "steering_throttle" else "controller")
    driver_spec = {k: v for k, v in spec.items() if k != "backbone_weights"}  # the weights are in the state
    driver = TorchDriver(driver_spec, "camera", "continuous" if throttle == "model" else "steer", state_dict=best_state,
                         camera_shape=_frame_shape(cache, data), cameras=("center",), output="clip",
                         preprocessing=pre.to_dict(), memory=tuple(config.memory),
                         state_input="previous_action" if inputs == "image_vector" else None, device=config.device)
    rows = run_dir.metrics()
    summary = {"model": config.model.name, "epochs": len(rows), "train_s": round(budget.elapsed, 2), "decode_s": round(decode_s, 2),
               "cache_built": cache.built, "parameters": count_parameters(model), "n_train": len(train_ds),
               "n_val": len(val_ds), "best_val_loss": best, "offline": offline, "selection_offline": selection_offline,
               "budget": {"epochs": config.epochs, "minutes": config.budget_minutes}}
    return Trained(config, driver, summary, ("epoch", "epoch"),
                   [(f"loss ({config.loss.upper()})", [("train_loss", "train"), ("val_loss", "validation")]),
                    ("validation steering error", [("val_mae", "MAE"), ("val_balanced_mae", "balanced MAE")])],
                   f"{config.model.name} behavior cloning (seed {config.seed})")


def selection_metrics(result: dict) -> dict:
    """The offline metrics of the drives that chose the kept epoch, from a run's result.json
    (runs written before the test drives were split off kept them as ``offline``)."""
    return result.get("selection_offline") or result["offline"]


def test_metrics(model, config: Config, pre: Preprocess, inputs: str, device) -> dict:
    """Offline steering metrics of ``model`` on ``config.test_data`` (centre camera, every row)."""
    data = read_datasets(config.test_data, skip_bad=config.skip_bad)
    if "center" not in data.cameras:
        raise ValueError(f"test_data {config.test_data[0]}: no center camera images")
    cache = DecodedCache(data, ["center"], pre, str(Path(config.test_data[0]) / ".drivelab_cache"))
    ds = DrivingDataset(data, pre, ["center"], cache, targets=config.targets, memory=tuple(config.memory),
                        rows=np.arange(len(data.steering)), inputs=inputs)
    pred, true = predict(model, ds, device)
    return {**steering_metrics(pred[:, 0], true[:, 0]), "rows": len(ds)}


def _cpu(state: dict) -> dict:
    return {k: v.detach().to("cpu") for k, v in state.items()}


def _frame_shape(cache: DecodedCache, data) -> tuple[int, int]:
    """The recorded frame size: live frames are rendered at it before the preprocessing."""
    from ..data.images import decode

    first = next(p for p in data.paths["center"] if p)
    return tuple(decode(first).shape[:2])
