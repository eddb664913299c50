"""The batched World as a Stable-Baselines3 VecEnv.

SB3 expects *same-step* autoreset: when car i's episode ends, ``step_wait`` returns
its reset observation at once and the last observation of the finished episode in
``infos[i]["terminal_observation"]`` (with ``"TimeLimit.truncated"`` for time-outs).
Stable-Baselines3 is an optional dependency (extra ``dev``); importing this module
needs it.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from .drive import DriveCore


class DriveSB3VecEnv(VecEnv):
    def __init__(self, num_envs: int = 8, style: str = "road", seed: int | None = None, **kwargs):
        self.core = DriveCore(num_envs, style, **kwargs)
        self.render_mode = None  # SB3 asks for it; frames come from DriveVectorEnv
        super().__init__(num_envs, self.core.single_observation_space, self.core.single_action_space)
        self._seed = seed
        self._actions = None

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        self._seed = seed
        return [None if seed is None else seed + i for i in range(self.num_envs)]

    def reset(self):
        seeds = None if self._seed is None else [self._seed + i for i in range(self.num_envs)]
        self.core.reset_cars(np.arange(self.num_envs), seeds)
        self._seed = None  # like SB3's envs: a seed applies to the next reset only
        return self.core.observe()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        rewards, term, trunc, _ = self.core.step(self._actions)
        done = term | trunc
        info = self.core.info_arrays()
        infos: list[dict[str, Any]] = [{k: v[i].item() for k, v in info.items()} for i in range(self.num_envs)]
        ended = np.flatnonzero(done)
        if len(ended):
            last = self.core.observe(ended)
            for j, i in enumerate(ended):
                infos[i]["terminal_observation"] = {k: v[j] for k, v in last.items()} if isinstance(last, dict) else last[j]
                infos[i]["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
            self.core.reset_cars(ended)
        return self.core.observe(), rewards, done, infos

    def close(self) -> None:
        pass

    # The World is one object, not a list of envs: attribute access goes to the core.
    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        owner = self.core if hasattr(self.core, attr_name) else self
        return [getattr(owner, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.core, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        return [getattr(self.core, method_name)(*method_args, **method_kwargs)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False] * len(self._get_indices(indices))
