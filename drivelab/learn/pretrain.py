"""Pretraining a ResNet-50 backbone here, on another task, where ImageNet weights cannot
be fetched (the RC-car thesis's frozen ResNet-50 was pretrained on ImageNet).

The task is lane-geometry regression from the simulator's camera: from one frame
(preprocessed as behavior cloning preprocesses it), predict the car's cte and heading
error and the lane's curvature 5, 10 and 20 m ahead. Frames come from cars placed at
random points of the ``circuit/train`` and ``road/train`` tracks, with random lateral
offsets and headings, under the ``rc`` realism profile (its palettes and camera
noise). No steering label is ever seen, so the behavior-cloning head on top of the
frozen backbone still learns the driving itself. The output is a torchvision-style
ResNet-50 state dict (``fc`` is the 5-output regression layer), the same format
``--backbone-weights`` reads.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

from ..drivers.preprocess import Preprocess, normalize
from ..envs.drive import DriveCore
from ..files import atomic_path
from ..models.resnet50 import IMAGENET_MEAN, IMAGENET_STD, ResNet50Backbone

TARGETS = ("cte / half width", "heading error (rad) x 5", "curvature 5 m x 20", "curvature 10 m x 20",
           "curvature 20 m x 20")


def _batch(cores: list[DriveCore], rng: np.random.Generator, pre: Preprocess):
    """One batch of frames and their lane-geometry targets, from fresh random poses."""
    images, targets = [], []
    for core in cores:
        n = core.n
        seeds = rng.integers(0, 2**31, size=n)
        core.reset_cars(np.arange(n), list(seeds), {"start_offset": rng.uniform(-1.0, 1.0, n) * core.lane_half.mean(),
                                                    "start_heading": rng.uniform(-0.35, 0.35, n)})
        car = core.world.car
        frames = core.observe()
        images.append(pre(frames))
        targets.append(np.stack([car.cte / core.half_width, 5.0 * car.heading_error, 20.0 * car.curv5,
                                 20.0 * car.curv10, 20.0 * car.curv20], axis=1))
    x = torch.from_numpy(normalize(np.concatenate(images))).permute(0, 3, 1, 2).contiguous()
    return x, torch.from_numpy(np.concatenate(targets).astype(np.float32))


def pretrain_backbone(out: str | Path, minutes: float = 10.0, batch_size: int = 32, seed: int = 0,
                      lr: float = 1e-3, progress=None, log=print) -> dict:
    """Train ResNet-50 on lane-geometry regression for ``minutes``; save its state dict."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    pre = Preprocess(70, 25, (66, 200))
    half = batch_size // 2
    cores = [DriveCore(half, style, obs_mode="camera", camera_shape=(160, 320), realism="rc", random_start=True,
                       tracks=f"{style}/train") for style in ("circuit", "road")]
    backbone = ResNet50Backbone()
    fc = nn.Linear(2048, len(TARGETS))
    mean = torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1)
    std = torch.tensor(IMAGENET_STD).view(1, 3, 1, 1)
    params = list(backbone.parameters()) + list(fc.parameters())
    opt = torch.optim.Adam(params, lr=lr)
    t0, steps, losses = time.perf_counter(), 0, []
    while time.perf_counter() - t0 < minutes * 60.0:
        x, y = _batch(cores, rng, pre)
        pred = fc(backbone(((x + 1.0) * 0.5 - mean) / std))
        loss = nn.functional.smooth_l1_loss(pred, y)
        opt.zero_grad()
        loss.backward()
        opt.step()
        steps += 1
        losses.append(loss.item())
        if progress is not None:
            progress(time.perf_counter() - t0, minutes * 60.0, f"step {steps}  loss {np.mean(losses[-20:]):.4f}")
        if steps % 50 == 0:
            log(f"step {steps}: loss {np.mean(losses[-50:]):.4f}")
    state = {**backbone.state_dict(), "fc.weight": fc.weight.detach(), "fc.bias": fc.bias.detach()}
    with atomic_path(out) as tmp:
        torch.save(state, tmp)
    return {"out": str(out), "task": "lane geometry: " + ", ".join(TARGETS), "steps": steps,
            "images": steps * batch_size, "minutes": round((time.perf_counter() - t0) / 60.0, 2),
            "loss_first": float(np.mean(losses[:20])) if losses else None,
            "loss_last": float(np.mean(losses[-20:])) if losses else None, "seed": seed}
