"""A torch policy as a driver: the module, its observation and how its output is read."""

from __future__ import annotations

import numpy as np
import torch

from ..envs import actions as A
from ..models import build_model

VECTOR_OBS = ("rays", "proprio", "state")


class TorchDriver:
    """Maps vector observations (rays / proprio / state, concatenated in that order of
    ``obs_mode``) through a torch module to actions.

    Output reading by ``action_mode``: ``continuous`` / ``steer`` / ``neat`` take the
    module's outputs squashed by tanh (neat: to [0, 1]); ``discrete`` the argmax.
    """

    uses_privileged = False

    def __init__(self, model_spec: dict, obs_mode="rays", action_mode: str = "steer", state_dict=None):
        modes = [obs_mode] if isinstance(obs_mode, str) else list(obs_mode)
        for m in modes:
            if m not in VECTOR_OBS:
                raise ValueError(f"TorchDriver reads vector observations ({', '.join(VECTOR_OBS)}), not {m!r}")
        A.action_space(action_mode)
        self.model_spec = dict(model_spec)
        self.obs_mode = modes[0] if len(modes) == 1 else modes
        self.action_mode = action_mode
        self.model = build_model(self.model_spec).eval()
        if state_dict is not None:
            self.model.load_state_dict(state_dict)

    def reset(self, n: int) -> None:
        pass

    def features(self, obs) -> np.ndarray:
        if isinstance(obs, dict):
            modes = self.obs_mode if isinstance(self.obs_mode, list) else [self.obs_mode]
            return np.concatenate([np.asarray(obs[m], dtype=np.float32) for m in modes], axis=1)
        return np.asarray(obs, dtype=np.float32)

    @torch.no_grad()
    def act(self, obs, state=None) -> np.ndarray:
        out = self.model(torch.from_numpy(self.features(obs))).numpy()
        if self.action_mode == "discrete":
            return out.argmax(axis=1)
        squashed = np.tanh(out)
        if self.action_mode == "neat":
            return (0.5 * (squashed + 1.0)).astype(np.float32)
        return squashed.astype(np.float32)

    # -- driver file --------------------------------------------------------------
    def config(self) -> dict:
        return {"model": self.model_spec, "obs_mode": self.obs_mode, "action_mode": self.action_mode,
                "throttle": "controller" if self.action_mode in ("steer", "discrete") else "model"}

    def state(self) -> dict:
        return {k: v.detach().clone() for k, v in self.model.state_dict().items()}

    @classmethod
    def from_file(cls, config: dict, state: dict) -> "TorchDriver":
        return cls(config["model"], config["obs_mode"], config["action_mode"], state_dict=state)
