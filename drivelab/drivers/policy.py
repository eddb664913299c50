"""A torch policy as a driver: the module, what it observes and how its output is read.

Inputs (see :mod:`drivelab.models`): camera frames become ``(N, C, H, W)`` floats -
in [0, 1] as they are (neuroevolution), or, with ``preprocessing`` (behavior cloning),
JPEG'd at the recording's quality, cropped, resized and normalised to [-1, 1] exactly
as the training images were. Several cameras, or ``memory = (n, m)`` (the last n frames,
m steps apart, oldest first), stack on channels. Vector observations (``rays``,
``proprio``, ``state``) are concatenated in ``obs_mode`` order; ``state_input =
"previous_action"`` feeds the driver's own last (steering, throttle) instead (the RC-car thesis's
CNN+MLP). A model that sees both takes ``(image, vector)``.

Output reading (``output``): ``tanh`` squashes unbounded outputs into the action box
(``neat``: into [0, 1]); ``clip`` clips them (regression heads trained on labels);
``argmax`` picks a bin (the default for the ``discrete`` action mode).
"""

from __future__ import annotations

import numpy as np
import torch

from ..envs import actions as A
from ..models import build_model, resolve_device
from .preprocess import Preprocess, grey as to_grey, normalize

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
                 camera_shape=(80, 80), cameras=("center",), output: str | None = None,
                 preprocessing: dict | None = None, memory=(1, 1), state_input: str | None = None,
                 device: str = "cpu", grey: bool = False):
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
        self.preprocessing = None if preprocessing is None else Preprocess.from_dict(preprocessing)
        self.memory = (int(memory[0]), int(memory[1]))
        if state_input not in (None, "previous_action"):
            raise ValueError(f"state_input {state_input!r}: expected None or 'previous_action'")
        self.state_input = state_input
        self.grey = bool(grey)  # frames to luma first (Felix Yu's DDQN input)
        self.model = build_model(self.model_spec).eval()
        if state_dict is not None:
            self.model.load_state_dict(state_dict)
        self.to(device)
        self._history: list[np.ndarray] = []
        self._previous: np.ndarray | None = None

    def to(self, device) -> "TorchDriver":
        """Run the model on ``device`` (``auto``: CUDA when present); inputs move once per step."""
        self.device = resolve_device(device)
        self.model.to(self.device)
        return self

    def reset(self, n: int) -> None:
        self._history = []
        self._previous = None

    # -- observations -> model inputs -------------------------------------------------
    def inputs(self, obs) -> list[torch.Tensor]:
        """The model's positional inputs for a batch of observations."""
        parts = obs if isinstance(obs, dict) else {self._single_key(): obs}
        out = []
        if "camera" in self.modes:
            frames = [parts[k] for k in camera_keys(self.cameras)]
            frames = frames[0] if len(frames) == 1 else np.concatenate(frames, axis=-1)
            if self.preprocessing is None:
                out.append(frames_to_tensor(self._remember(to_grey(frames) if self.grey else frames)))
            else:
                img = self._remember(self.preprocessing.live(frames))
                out.append(torch.from_numpy(normalize(img)).permute(0, 3, 1, 2).contiguous())
        if self.state_input == "previous_action":
            n = len(out[0]) if out else len(next(iter(parts.values())))
            if self._previous is None or len(self._previous) != n:
                self._previous = np.zeros((n, 2), dtype=np.float32)
            out.append(torch.from_numpy(self._previous.copy()))
        vec = [np.asarray(parts[m], dtype=np.float32) for m in self.modes if m in VECTOR_OBS]
        if vec:
            out.append(torch.from_numpy(np.concatenate(vec, axis=1)))
        return out

    def _remember(self, frames: np.ndarray) -> np.ndarray:
        """With memory (n, m): the frames of n steps m apart, oldest first, on channels
        (the first frames of a run repeat the oldest one available)."""
        n, m = self.memory
        if n == 1:
            return frames
        depth = (n - 1) * m + 1
        if self._history and self._history[-1].shape != frames.shape:
            self._history = []
        self._history = (self._history + [frames])[-depth:]
        picks = [self._history[max(len(self._history) - 1 - k * m, 0)] for k in range(n - 1, -1, -1)]
        return np.concatenate(picks, axis=-1)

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
        inputs = [x.to(self.device, non_blocking=True) for x in self.inputs(obs)]
        actions = self.actions(self.model(*inputs).cpu().numpy())
        if self.state_input == "previous_action":
            a = np.asarray(actions, dtype=np.float32).reshape(len(actions), -1)
            self._previous = np.concatenate([a, np.zeros((len(a), 2), np.float32)], axis=1)[:, :2]
        return actions

    # -- driver file --------------------------------------------------------------
    def config(self) -> dict:
        return {"model": self.model_spec, "obs_mode": self.obs_mode, "action_mode": self.action_mode,
                "output": self.output, "camera_shape": list(self.camera_shape), "cameras": list(self.cameras),
                "preprocessing": None if self.preprocessing is None else self.preprocessing.to_dict(),
                "memory": list(self.memory), "state_input": self.state_input, "grey": self.grey,
                "throttle": "controller" if self.action_mode in ("steer", "discrete") else "model"}

    def state(self) -> dict:
        return {k: v.detach().to("cpu", copy=True) for k, v in self.model.state_dict().items()}

    @classmethod
    def from_file(cls, config: dict, state: dict, device: str = "cpu") -> "TorchDriver":
        return cls(config["model"], config["obs_mode"], config["action_mode"], state_dict=state,
                   camera_shape=config.get("camera_shape", (80, 80)), cameras=config.get("cameras", ("center",)),
                   output=config.get("output"), preprocessing=config.get("preprocessing"),
                   memory=config.get("memory", (1, 1)), state_input=config.get("state_input"), device=device,
                   grey=config.get("grey", False))
