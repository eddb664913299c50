"""Neuroevolution presets: the policy, the episodes, and each method's defaults, with sources.

``seed001``: the neuroevolution study's setting - 80x80x3 raw RGB into the neuroevolution study (DQN "Atari") CNN,
15 discrete steering bins with the speed held, Eq. 1 or Eq. 2 reward on ``road/train``,
episodes ending beyond 1.75 m of cte (the seed001 suite's rule).

``rays``: a 16-32-1 tanh MLP on the 12 rays and the 4 proprio values, steering only
(speed held); it learns the road in minutes on two cores. Its inputs are standardised
by means and stds measured on generation 0's episodes (Salimans et al. normalise
observations the same way): the side rays move by a few thousandths of their range as
the car drifts across its lane, too little for unnormalised weights to notice.

Each method's defaults are its ``Config``'s field defaults (es.py, ga.py, rs.py,
cmaes.py); a preset sets only what differs. Where the values come from:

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

PRESETS: dict[str, dict] = {
    "seed001": {
        "policy": {"model": {"name": "atari_cnn", "input_shape": [80, 80], "outputs": 15},
                   "obs_mode": "camera", "action_mode": "discrete", "camera_shape": [80, 80]},
        "style": "road", "episodes": 1, "episode_steps": 600, "selection": {"episodes": 2, "steps": 600},
        "cte_limit": 1.75, "random_start": False, "chunk": 8, "budget_steps": 100_000,  # chunk: fastest end to end (bench_population)
        "eval_suites": ["seed001", "road/test"],
        "methods": {  # only what differs from each method's Config defaults
            "es": {},
            "ga": {"sigma": 0.005, "ga": {"truncation": 8}},
            "rs": {},
            "cmaes": {"sigma": 0.005},
        },
        "sweep": {"es": {"sigma": [0.005, 0.02, 0.05]}, "ga": {"sigma": [0.002, 0.005, 0.01]},
                  "cmaes": {"sigma": [0.002, 0.005, 0.01]}},
    },
    "rays": {
        "policy": {"model": {"name": "mlp", "sizes": [16, 32, 1]}, "normalize": True, "obs_mode": ["rays", "proprio"],
                   "action_mode": "steer"},
        "style": "road", "episodes": 2, "episode_steps": 600,
        "cte_limit": 1.75, "random_start": True, "chunk": 16, "budget_steps": 2_000_000,
        "eval_suites": ["road/test", "seed001"], "pop": 48, "sigma": 0.1,
        "methods": {
            "es": {"es": {"lr": 0.03}},
            "ga": {},
            "rs": {"sigma": 0.0},  # each network's own initialisation, as the neuroevolution study
            "cmaes": {},
        },
        "sweep": {"es": {"sigma": [0.05, 0.1, 0.2]}, "ga": {"sigma": [0.05, 0.1, 0.2]},
                  "cmaes": {"sigma": [0.05, 0.1, 0.2]}},
    },
}
