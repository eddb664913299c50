"""Why ES (and CMA-ES) stall on the neuroevolution study's CNN: the figures docs/results.md quotes.

    python docs/seed001_diagnostics.py results/seed001

1. Per ES and CMA-ES run of the study: the generations in which all perturbed networks drove the same
   training episode (``fitness_best == fitness_mean`` in metrics.jsonl), the best
   validation score, the first generation past 200 (the drive-straight plateau) and, where
   metrics.jsonl logs it (CMA-ES), the range of the adapted step size.
2. How much the CNN's action depends on the image: 400 camera frames of road/val roads
   1000-1002 (driven with random steering bins 5-9, seed 0); for 16 random networks of each
   initialisation (``torch``, ``keras``) the share of frames on the network's most frequent
   action, and the action each trained ES and CMA-ES driver picks on them.
3. The same share with virtual batch normalization (``policy.model.vbn``): the same 16
   networks of each initialisation normalised on the reference batch a seed-0 run of the
   seed001 preset collects (32, 64 and 128 frames of ``road/train``), and, given a VBN
   pilot's results folder (``--pilot results/vbn_pilot``), each of its trained drivers
   found there.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

import drivelab.envs  # noqa: F401 - registers the envs
from drivelab import learn
from drivelab.drivers.policy import frames_to_tensor
from drivelab.drivers.saved import load_driver
from drivelab.learn.evolution import collect_reference
from drivelab.models import build_model

SPEC = {"name": "atari_cnn", "input_shape": [80, 80], "outputs": 15}


def runs(root: Path) -> list[Path]:
    return [run for pattern in ("es_*/seed=0", "cmaes_*/seed=0") for run in sorted((root / "runs").glob(pattern))
            if (run / "result.json").exists()]  # finished runs only


def ties(root: Path) -> None:
    print("| run | generations | all episodes equal | best validation | first past 200 | step size |")
    print("|---|---:|---:|---:|---:|---:|")
    for run in runs(root):
        rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
        tied = sum(r["fitness_best"] == r["fitness_mean"] for r in rows)
        past = next((r["generation"] for r in rows if r["val_best"] > 200), "never")
        sigmas = [r["sigma"] for r in rows if "sigma" in r]
        step = f"{min(sigmas):.3f}-{max(sigmas):.3f}" if sigmas else "-"
        print(f"| {run.parent.name} | {len(rows)} | {tied} | {rows[-1]['val_best']:.1f} | {past} | {step} |")


def frames() -> np.ndarray:
    env = gym.make("drivelab/Road-v0", obs_mode="camera", camera_shape=(80, 80), action_mode="discrete",
                   tracks=[1000, 1001, 1002])
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=0)
    out = []
    for _ in range(400):
        out.append(obs)
        obs, _, terminated, truncated, _ = env.step(int(rng.integers(5, 10)))
        if terminated or truncated:
            obs, _ = env.reset()
    return np.stack(out)


def modal_share(actions: np.ndarray) -> float:
    return float(np.bincount(actions).max() / len(actions))


def spread(root: Path, images: np.ndarray) -> None:
    x = frames_to_tensor(images)
    for init in ("torch", "keras"):
        shares = []
        for seed in range(16):
            torch.manual_seed(seed)
            with torch.no_grad():
                shares.append(modal_share(build_model({**SPEC, "init": init})(x).argmax(1).numpy()))
        print(f"random networks, {init} initialisation: {np.mean(shares):.1%} of the frames on their modal action "
              f"(mean of 16)")
    for run in runs(root):
        if not (run / "driver.pt").exists():  # the repository keeps a run's numbers, not its network
            print(f"{run.parent.name}: no driver.pt here (the study writes it: rerun this run to get its actions)")
            continue
        actions = np.asarray(load_driver(run, action_mode="discrete").act(images)).ravel()
        print(f"{run.parent.name}: action {np.bincount(actions).argmax()} on {modal_share(actions):.1%} of the frames")


def vbn_spread(images: np.ndarray, pilot: Path | None) -> None:
    x = frames_to_tensor(images)
    for size in (32, 64, 128):
        config = learn.make_config("es", preset="seed001", budget_steps=1,
                                   policy={"model": {**SPEC, "vbn": size}})
        reference = torch.from_numpy(collect_reference(config)[0])
        for init in ("torch", "keras"):
            shares = []
            for seed in range(16):
                torch.manual_seed(seed)  # VBN draws no random numbers: the same weights as above
                model = build_model({**SPEC, "init": init, "vbn": size})
                model.set_reference(reference)
                with torch.no_grad():
                    shares.append(modal_share(model(x).argmax(1).numpy()))
            print(f"random networks, {init} initialisation, VBN on {size} reference frames: {np.mean(shares):.1%} "
                  f"of the frames on their modal action (mean of 16)")
    for run in sorted(pilot.glob("runs/*/seed=*")) if pilot else []:
        if (run / "driver.pt").exists():
            actions = np.asarray(load_driver(run, action_mode="discrete").act(images)).ravel()
            print(f"{run.parent.name}/{run.name}: action {np.bincount(actions).argmax()} on "
                  f"{modal_share(actions):.1%} of the frames")


if __name__ == "__main__":
    args = sys.argv[1:]
    pilot = Path(args.pop(args.index("--pilot") + 1)) if "--pilot" in args else None
    args = [a for a in args if a != "--pilot"]
    root = Path(args[0] if args else "results/seed001")
    ties(root)
    images = frames()
    spread(root, images)
    vbn_spread(images, pilot)
