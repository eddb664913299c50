"""The batched World as a Stable-Baselines3 VecEnv.

SB3 expects *same-step* autoreset: when car i's episode ends, ``step_wait`` returns
its reset observation at once and the last observation of the finished episode in
``infos[i]["terminal_observation"]`` (with ``"TimeLimit.truncated"`` for time-outs).
Stable-Baselines3 is an optional dependency (extra ``dev``); importing this module
needs it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from .drive import DriveCore


class DriveSB3VecEnv(VecEnv):
    """``num_envs`` cars of one World. ``max_episode_steps`` defaults to the registered
    envs' 1,200 so every episode ends (an ``intervene`` episode on a circuit otherwise
    never would, and ``VecMonitor`` would report nothing); pass ``None`` to disable it.
    ``set_options({"track_seed": N})`` (or one dict per car) pins the next reset's track.
    Attributes: per-car arrays of the World (``track_seeds``, ``max_cte``...) are read and
    written per index; a setting the cars share (``target_speed``) only for all of them.
    """

    def __init__(self, num_envs: int = 8, style: str = "road", seed: int | None = None, **kwargs):
        from . import DEFAULT_MAX_EPISODE_STEPS

        kwargs.setdefault("max_episode_steps", DEFAULT_MAX_EPISODE_STEPS)
        self.core = DriveCore(num_envs, style, **kwargs)
        self.render_mode = None  # SB3 asks for it; frames come from DriveVectorEnv
        super().__init__(num_envs, self.core.single_observation_space, self.core.single_action_space)
        if seed is not None:
            self.seed(seed)
        self._actions = None

    def reset(self):
        cars = np.arange(self.num_envs)
        pins = [options.get("track_seed") for options in self._options]
        for group in (cars[[p is None for p in pins]], cars[[p is not None for p in pins]]):  # free, pinned
            if len(group):
                pinned = None if pins[group[0]] is None else {"track_seed": [pins[i] for i in group]}
                self.core.reset_cars(group, [self._seeds[i] for i in group], pinned)
        self._reset_seeds()  # like SB3's envs: seeds and options apply to the next reset only
        self._reset_options()
        return self.core.observe()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        rewards, term, trunc, ev = self.core.step(self._actions)
        done = term | trunc
        info = self.core.info_arrays(ev)
        infos: list[dict[str, Any]] = [{**{k: v[i].item() for k, v in info.items()},
                                        "TimeLimit.truncated": bool(trunc[i] and not term[i])}
                                       for i in range(self.num_envs)]  # as DummyVecEnv: every step
        ended = np.flatnonzero(done)
        if len(ended):
            last = self.core.observe(ended)
            for j, i in enumerate(ended):
                infos[i]["terminal_observation"] = {k: v[j] for k, v in last.items()} if isinstance(last, dict) else last[j]
            self.core.reset_cars(ended)
        return self.core.observe(), rewards, done, infos

    def close(self) -> None:
        pass

    # The World is one object, not a list of envs: attributes are the core's.
    def _per_car(self, value) -> bool:
        return isinstance(value, np.ndarray) and value.ndim >= 1 and len(value) == self.num_envs

    def _all(self, what: str, name: str, idx: list[int]) -> None:
        if sorted(idx) != list(range(self.num_envs)):
            raise ValueError(f"{what} {name!r}: one setting of the World shared by all {self.num_envs} cars; "
                             f"use indices=None (all cars), not {idx}")

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        idx = list(self._get_indices(indices))
        value = getattr(self.core if hasattr(self.core, attr_name) else self, attr_name)
        return [value[i] for i in idx] if self._per_car(value) else [value] * len(idx)

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        idx = list(self._get_indices(indices))
        current = getattr(self.core, attr_name, None)
        if self._per_car(current):
            current[idx] = value
            return
        self._all("set_attr", attr_name, idx)
        setattr(self.core, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        idx = list(self._get_indices(indices))
        self._all("env_method", method_name, idx)
        return [getattr(self.core, method_name)(*method_args, **method_kwargs)] * len(idx)

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False] * len(self._get_indices(indices))
