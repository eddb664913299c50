"""Every method's presets, in one place and one form: ``PRESETS[preset][method]`` holds the
settings that differ from the method's ``Config`` defaults; ``SWEEPS`` the values
``--sweep KEY`` runs when none are given. ``drivelab train METHOD --preset NAME`` starts
from them (``DEFAULT_PRESET`` without ``--preset``). Behavior cloning, DAgger and AGBC have no
presets: their experiment files are in ``drivelab/configs/``.

``seed001``: the neuroevolution study's setting - 80x80x3 raw RGB into the neuroevolution study (DQN "Atari") CNN,
15 discrete steering bins with the speed held, Eq. 1 or Eq. 2 reward on ``road/train``,
episodes ending beyond 1.75 m of cte (the seed001 suite's rule).

``rays``: a 16-32-1 tanh MLP on the 12 rays and the 4 proprio values, steering only
(speed held); it learns the road in minutes on two cores. Its inputs are standardised
by means and stds measured on generation 0's episodes (Salimans et al. normalise
observations the same way): the side rays move by a few thousandths of their range as
the car drifts across its lane, too little for unnormalised weights to notice.

``seed003``: NEAT on the NEAT driving paper's ninety-degree tracks (its INI is in neat.py).

Double DQN's two presets follow Felix Yu's Donkey DDQN on the camera (seed001) and a
16-64-64-15 MLP on rays. Where the neuroevolution values come from:

=======  ========================================================================
es       OpenAI ES (Salimans et al. 2017): mirrored sampling, centered ranks, Adam
         lr 0.01, l2 0.005, sigma 0.02 (seed001); the plain ES of the neuroevolution study /
         Karpathy's notebook: standardised returns (``es.variant: plain``)
ga       Such et al. 2017: truncation T, sigma 0.002-0.005 for big nets (seed001:
         0.005), one elite picked among the top candidates re-evaluated on
         validation episodes
rs       the neuroevolution study: every generation fresh from the initial distribution (the
         network's own initialisation), best kept
cmaes    pycma defaults (Hansen); sep-CMA (diagonal) above 1,000 parameters; sigma0
         as the GA's
=======  ========================================================================
The rays preset's sigma and lr are larger: its 577 weights see inputs of order one.
"""

from __future__ import annotations

import copy

from .base import ConfigError

# fixed input scaling for DDQN's rays preset: 12 rays in [0, 1], then speed (m/s), steering
# angle (rad), yaw rate (rad/s), longitudinal acceleration (m/s^2)
RAYS_NORM = [[0.5] * 12 + [8.0, 0.0, 0.0, 0.0], [0.3] * 12 + [3.0, 0.2, 0.5, 2.0]]

_SEED001_EVOLUTION = {
    "policy": {"model": {"name": "atari_cnn", "input_shape": [80, 80], "outputs": 15},
               "obs_mode": "camera", "action_mode": "discrete", "camera_shape": [80, 80]},
    "style": "road", "episodes": 1, "episode_steps": 600, "selection": {"episodes": 2, "steps": 600},
    "cte_limit": 1.75, "random_start": False, "chunk": 8, "budget_steps": 100_000,  # chunk: fastest end to end (bench_population)
    "eval_suites": ["seed001", "road/test"],
}
_RAYS_EVOLUTION = {
    "policy": {"model": {"name": "mlp", "sizes": [16, 32, 1]}, "normalize": True, "obs_mode": ["rays", "proprio"],
               "action_mode": "steer"},
    "style": "road", "episodes": 2, "episode_steps": 600,
    "cte_limit": 1.75, "random_start": True, "chunk": 16, "budget_steps": 2_000_000,
    "eval_suites": ["road/test", "seed001"], "pop": 48, "sigma": 0.1,
}

PRESETS: dict[str, dict[str, dict]] = {
    "rays": {
        "es": {**_RAYS_EVOLUTION, "es": {"lr": 0.03}},
        "ga": _RAYS_EVOLUTION,
        "rs": {**_RAYS_EVOLUTION, "sigma": 0.0},  # each network's own initialisation, as the neuroevolution study
        "cmaes": _RAYS_EVOLUTION,
        "ddqn": {"model": {"name": "mlp", "sizes": [16, 64, 64, 15], "norm": RAYS_NORM},
                 "obs_mode": ["rays", "proprio"], "num_envs": 8, "lr": 3e-4, "buffer_size": 100_000,
                 "learning_starts": 1_000, "eps_steps": 50_000, "target_sync": 1_000, "train_every": 2,
                 "random_start": True, "selection": {"every": 25_000}, "checkpoint_every": 200_000,
                 "eval_suites": ["road/test", "seed001"], "budget_steps": 3_000_000},
    },
    "seed001": {
        "ddqn": {"model": {"name": "atari_cnn", "input_shape": [80, 80], "outputs": 15}, "obs_mode": "camera",
                 "eval_suites": ["seed001", "road/test"], "budget_steps": 300_000},
        "es": _SEED001_EVOLUTION,
        "ga": {**_SEED001_EVOLUTION, "sigma": 0.005, "ga": {"truncation": 8}},
        "rs": _SEED001_EVOLUTION,
        "cmaes": {**_SEED001_EVOLUTION, "sigma": 0.005},
    },
    "seed003": {"neat": {}},
}

# (preset, method) -> {key: values}; preset None: the method's own grid (it has no presets)
SWEEPS: dict[tuple[str | None, str], dict[str, list]] = {
    ("rays", "es"): {"sigma": [0.05, 0.1, 0.2]},
    ("rays", "ga"): {"sigma": [0.05, 0.1, 0.2]},
    ("rays", "cmaes"): {"sigma": [0.05, 0.1, 0.2]},
    ("seed001", "es"): {"sigma": [0.005, 0.02, 0.05]},
    ("seed001", "ga"): {"sigma": [0.002, 0.005, 0.01]},
    ("seed001", "cmaes"): {"sigma": [0.002, 0.005, 0.01]},
    (None, "dagger"): {"iterations": [4, 8, 12], "decay": [-0.02, -0.05, -0.08],  # the RC-car thesis's §3.5
                       "iteration_length": [400, 600, 800, 1200, 1600, 2000]},
}


DEFAULT_PRESET = {"es": "rays", "ga": "rays", "rs": "rays", "cmaes": "rays", "ddqn": "seed001", "neat": "seed003"}


def presets_of(method: str) -> tuple[str, ...]:
    """The presets a method has, its default first (none: it starts from its Config)."""
    names = [p for p, methods in PRESETS.items() if method in methods]
    return tuple(sorted(names, key=lambda p: p != DEFAULT_PRESET.get(method)))


def defaults(method: str, preset: str | None) -> dict:
    """A method's starting settings under ``preset`` (None: its default preset, or none)."""
    names = presets_of(method)
    if not names:
        if preset is not None:
            raise ConfigError(f"{method} has no presets (got {preset!r}); its experiment files are in configs/ "
                              f"(--config FILE)")
        return {}
    preset = preset or names[0]
    if preset not in names:
        raise ConfigError(f"unknown preset {preset!r} for {method}; expected one of {', '.join(names)}")
    return {"preset": preset, **copy.deepcopy(PRESETS[preset][method])}


def has_sweeps(method: str) -> bool:
    return any(m == method for _, m in SWEEPS)


def default_sweep(method: str, preset: str | None, key: str) -> list:
    """The values ``--sweep KEY`` runs when none are given."""
    names = presets_of(method)
    sweeps = SWEEPS.get((preset or (names[0] if names else None), method), {})
    if key not in sweeps:
        known = f" (it has {', '.join(sweeps)})" if sweeps else ""
        raise ConfigError(f"--sweep {key}: no default values for {key}{known}; give them: {key}=a,b,c")
    return list(sweeps[key])
