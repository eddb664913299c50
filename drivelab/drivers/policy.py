"""A torch policy as a driver: the module, what it observes and how its output is read.

Inputs (see :mod:`drivelab.models`): camera frames become ``(N, C, H, W)`` floats in
[0, 1] (several cameras stacked on channels, in ``cameras`` order); vector observations
(``rays``, ``proprio``, ``state``) are concatenated in ``obs_mode`` order. A model that
sees both takes ``(image, vector)``.

Output reading (``output``): ``tanh`` squashes unbounded outputs into the action box
(``neat``: into [0, 1]); ``clip`` clips them (regression heads trained on labels);
``argmax`` picks a bin (the default for the ``discrete`` action mode).
"""

from __future__ import annotations

import numpy as np
import torch

from ..envs import actions as A
from ..models import build_model

VECTOR_OBS = ("rays", "proprio", "state")
OUTPUTS = ("tanh", "clip", "argmax")


def camera_keys(cameras) -> list[str]:
    """The observation keys of the cameras, as the envs name them."""
    cams = list(cameras)
    return ["camera"] if len(cams) == 1 else [f"camera_{c}" for c in cams]


def frames_to_tensor(frames: np.ndarray) -> torch.Tensor:
    """(N, H, W, C) uint8 -> (N, C, H, W) float32 in [0, 1]."""
    return torch.from_numpy(np.ascontiguousarray(frames)).permute(0, 3, 1, 2).float().div_(255.0)


class TorchDriver:
    """A torch module over camera and/or vector observations, batched over cars."""

    uses_privileged = False

    def __init__(self, model_spec: dict, obs_mode="rays", action_mode: str = "steer", state_dict=None,
                 camera_shape=(80, 80), cameras=("center",), output: str | None = None):
        modes = [obs_mode] if isinstance(obs_mode, str) else list(obs_mode)
        for m in modes:
            if m != "camera" and m not in VECTOR_OBS:
                raise ValueError(f"TorchDriver observes camera and {', '.join(VECTOR_OBS)}, not {m!r}")
        A.action_space(action_mode)
        output = output or ("argmax" if action_mode == "discrete" else "tanh")
        if output not in OUTPUTS:
            raise ValueError(f"unknown output reading {output!r}; expected one of {', '.join(OUTPUTS)}")
        self.model_spec = dict(model_spec)
        self.obs_mode = modes[0] if len(modes) == 1 else modes
        self.modes = modes
        self.action_mode = action_mode
        self.output = output
        self.camera_shape = tuple(int(s) for s in camera_shape)
        self.cameras = tuple([cameras] if isinstance(cameras, str) else cameras)
        self.model = build_model(self.model_spec).eval()
        if state_dict is not None:
            self.model.load_state_dict(state_dict)

    def reset(self, n: int) -> None:
        pass

    # -- observations -> model inputs -------------------------------------------------
    def inputs(self, obs) -> list[torch.Tensor]:
        """The model's positional inputs for a batch of observations."""
        parts = obs if isinstance(obs, dict) else {self._single_key(): obs}
        out = []
        if "camera" in self.modes:
            frames = [parts[k] for k in camera_keys(self.cameras)]
            out.append(frames_to_tensor(frames[0] if len(frames) == 1 else np.concatenate(frames, axis=-1)))
        vec = [np.asarray(parts[m], dtype=np.float32) for m in self.modes if m in VECTOR_OBS]
        if vec:
            out.append(torch.from_numpy(np.concatenate(vec, axis=1)))
        return out

    def _single_key(self) -> str:
        return "camera" if self.modes == ["camera"] else self.modes[0]

    def actions(self, out: np.ndarray) -> np.ndarray:
        """Raw model outputs (N, K) -> actions of the driver's mode."""
        if self.output == "argmax":
            return out.argmax(axis=1)
        if self.output == "clip":
            lo = 0.0 if self.action_mode == "neat" else -1.0
            return np.clip(out, lo, 1.0).astype(np.float32)
        squashed = np.tanh(out)
        if self.action_mode == "neat":
            return (0.5 * (squashed + 1.0)).astype(np.float32)
        return squashed.astype(np.float32)

    @torch.no_grad()
    def act(self, obs, state=None) -> np.ndarray:
        return self.actions(self.model(*self.inputs(obs)).numpy())

    # -- driver file --------------------------------------------------------------
    def config(self) -> dict:
        return {"model": self.model_spec, "obs_mode": self.obs_mode, "action_mode": self.action_mode,
                "output": self.output, "camera_shape": list(self.camera_shape), "cameras": list(self.cameras),
                "throttle": "controller" if self.action_mode in ("steer", "discrete") else "model"}

    def state(self) -> dict:
        return {k: v.detach().clone() for k, v in self.model.state_dict().items()}

    @classmethod
    def from_file(cls, config: dict, state: dict) -> "TorchDriver":
        return cls(config["model"], config["obs_mode"], config["action_mode"], state_dict=state,
                   camera_shape=config.get("camera_shape", (80, 80)), cameras=config.get("cameras", ("center",)),
                   output=config.get("output"))
