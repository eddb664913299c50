"""Stable-Baselines3 policies as drivers, loaded without unpickling code.

An SB3 model file (``model.zip``) holds a ``data`` JSON, whose class and space entries
are cloudpickled (loading them runs whatever code they name), and ``policy.pth``, a
plain state dict. :func:`from_zip` reads only the JSON's plain fields (the policy
class's module, ``policy_kwargs`` when it is plain JSON such as ``net_arch``, and the
spaces' readable shape, dtype and bounds) and ``policy.pth`` with
``torch.load(weights_only=True)``, then rebuilds the policy from SB3's own classes:
``DQNPolicy`` for DQN, ``ActorCriticPolicy`` for PPO and A2C (their ``MultiInput``
versions for Dict observations). A model trained with a custom activation or feature
extractor (pickled callables) is refused with a message that says so.

What it observes follows from the saved observation space: a Dict's keys are
drivelab's obs modes; a Box of (H, W, 3) or (3, H, W) uint8 is the camera; (4,) is
``proprio``, (6,) ``state``, any other (n,) ``rays`` with n rays. The action space
gives the mode: Discrete(15) ``discrete``, Box(1) ``steer``, Box(2) ``continuous``,
Box(4) in [0, 1] ``neat``. In a driver file (kind ``sb3``) the same plain facts are the
config and the state dict the state.
"""

from __future__ import annotations

import io
import json
import re
import zipfile
from pathlib import Path

import numpy as np
import torch

from ..envs.drive import PROPRIO_FIELDS, STATE_FIELDS


class SB3Error(ValueError):
    """A model file this loader cannot rebuild without unpickling."""


def _space_shape(entry: dict, what: str, path) -> list[int]:
    shape = entry.get("_shape") if isinstance(entry, dict) else None
    if shape is None:
        raise SB3Error(f"{path}: the {what} has no readable shape")
    return [int(s) for s in shape]


def _plain(entry, what: str, path):
    if isinstance(entry, dict) and ":serialized:" in entry:
        raise SB3Error(f"{path}: {what} is pickled code (a custom class or function); this loader rebuilds only "
                       "SB3's built-in policies with plain settings such as net_arch - load it with SB3 itself "
                       "if you trust the file")
    return entry


TRAINING_ONLY = ("optimizer_class", "optimizer_kwargs")
CLASS_SETTINGS = {"activation_fn": "torch.nn"}  # a setting naming a class, and the module it must come from


CLASS_TEXT = re.compile(r"^<class '([A-Za-z_][\w.]*)'>$")


def _torch_class(entry, key: str, path):
    """A class setting of policy_kwargs (``activation_fn``), from SB3's text of it: one of
    torch's own classes, kept by name; anything else is refused as code."""
    m = CLASS_TEXT.match(entry) if isinstance(entry, str) else None
    prefix = CLASS_SETTINGS[key]
    if m is None or not m.group(1).startswith(prefix + "."):
        if isinstance(entry, str):
            raise SB3Error(f"{path}: policy_kwargs.{key} is {entry}, not one of {prefix}'s classes; this loader "
                           "rebuilds only SB3's built-in policies - load it with SB3 itself if you trust the file")
        return _plain(entry, f"policy_kwargs.{key}", path)
    name = m.group(1).rsplit(".", 1)[1]
    import importlib

    if getattr(importlib.import_module(prefix), name, None) is None:
        raise SB3Error(f"{path}: policy_kwargs.{key} names {m.group(1)}, which this torch does not have")
    return f"{prefix}.{name}"  # kept as a name: a driver's config stays JSON


def _policy_kwargs(kwargs: dict) -> dict:
    """policy_kwargs with the class settings' names turned back into torch's classes."""
    import importlib

    out = dict(kwargs)
    for key in CLASS_SETTINGS:
        if isinstance(out.get(key), str):
            module, _, name = out[key].rpartition(".")
            out[key] = getattr(importlib.import_module(module), name)
    return out


def read_zip(path: str | Path) -> tuple[dict, dict]:
    """(config, state dict) of an SB3 model file, from its plain parts only."""
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as z:
            data = json.loads(z.read("data"))
            weights = z.read("policy.pth")
    except (zipfile.BadZipFile, KeyError, json.JSONDecodeError, OSError) as exc:
        raise SB3Error(f"{path}: not a Stable-Baselines3 model file ({type(exc).__name__}: {exc})") from None
    try:
        state = torch.load(io.BytesIO(weights), weights_only=True, map_location="cpu")
    except Exception as exc:  # noqa: BLE001 - torch raises many kinds for a damaged file; all mean the same
        raise SB3Error(f"{path}: policy.pth is not a readable torch state dict "
                       f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else 'damaged'})") from None
    module = data.get("policy_class", {}).get("__module__", "")
    algo = {"stable_baselines3.dqn.policies": "dqn", "stable_baselines3.common.policies": "actor_critic"}.get(module)
    if algo is None:
        raise SB3Error(f"{path}: policy module {module!r}; this loader knows DQN and actor-critic (PPO, A2C) policies")
    # SB3 pickles policy_kwargs whole when a value is a class, and writes each entry beside it
    # as JSON or as the class's text ("<class 'torch.nn.modules.activation.ReLU'>"): read those.
    # The optimizer only trains, and predicting never needs it (a default A2C names RMSprop).
    kwargs = {k: v for k, v in (data.get("policy_kwargs", {}) or {}).items()
              if not k.startswith(":") and k not in TRAINING_ONLY}
    for k, v in kwargs.items():
        kwargs[k] = _torch_class(v, k, path) if k in CLASS_SETTINGS else _plain(v, f"policy_kwargs.{k}", path)
    obs = data.get("observation_space", {})
    act = data.get("action_space", {})
    cfg = {"algo": algo, "policy_kwargs": kwargs, **_obs_config(obs, path), **_action_config(act, path)}
    return cfg, state


def _obs_config(obs: dict, path) -> dict:
    kind = obs.get(":type:", "")
    if "Dict" in kind:
        keys = list(obs.get("spaces", {}).keys()) if isinstance(obs.get("spaces"), dict) else []
        if not keys:
            raise SB3Error(f"{path}: a Dict observation space whose keys are not readable")
        modes = ["camera" if k.startswith("camera") else k for k in keys]
        return {"obs_mode": modes, "multi_input": True, "obs_shapes": {}}
    shape = _space_shape(obs, "observation space", path)
    if len(shape) == 3:
        channels_first = shape[0] == 3 and shape[2] != 3
        hw = shape[1:] if channels_first else shape[:2]
        return {"obs_mode": "camera", "camera_shape": hw, "channels_first": channels_first, "multi_input": False}
    n = shape[0]
    mode = {len(PROPRIO_FIELDS): "proprio", len(STATE_FIELDS): "state"}.get(n, "rays")
    return {"obs_mode": mode, "n_rays": n if mode == "rays" else 12, "multi_input": False}


def _action_config(act: dict, path) -> dict:
    kind = act.get(":type:", "")
    if "Discrete" in kind:
        n = int(act.get("n", 0))
        if n != 15:
            raise SB3Error(f"{path}: Discrete({n}) actions; drivelab's discrete mode has 15 steering bins")
        return {"action_mode": "discrete"}
    shape = _space_shape(act, "action space", path)
    low = str(act.get("low", ""))
    mode = {1: "steer", 2: "continuous", 4: "neat"}.get(shape[0] if shape else 0)
    if mode is None or (mode == "neat" and "-1" in low):
        raise SB3Error(f"{path}: action space of shape {shape} matches no drivelab action mode")
    return {"action_mode": mode}


class SB3Driver:
    """An SB3 DQN or actor-critic policy acting deterministically on batched observations."""

    uses_privileged = False

    def __init__(self, config: dict, state: dict, device: str = "cpu"):
        from ..envs.drive import DriveCore

        self.cfg = dict(config)
        self.obs_mode = config["obs_mode"]
        self.action_mode = config["action_mode"]
        if "camera_shape" in config:
            self.camera_shape = tuple(config["camera_shape"])
        core = DriveCore(1, "road", obs_mode=self.obs_mode, action_mode=self.action_mode,
                         camera_shape=getattr(self, "camera_shape", (80, 80)), n_rays=config.get("n_rays", 12))
        obs_space = core.single_observation_space
        if config.get("channels_first"):
            from gymnasium import spaces

            h, w = self.camera_shape
            obs_space = spaces.Box(0, 255, (3, h, w), dtype=np.uint8)
        policy_cls = self._policy_class(config)
        self.policy = policy_cls(obs_space, core.single_action_space, lambda _: 0.0, **_policy_kwargs(config.get("policy_kwargs", {})))
        try:
            self.policy.load_state_dict(state)
        except RuntimeError as exc:
            raise SB3Error(f"the SB3 policy's weights do not fit its settings: {str(exc).splitlines()[0]}") from None
        self.policy.set_training_mode(False)
        self.policy.to(device)

    @staticmethod
    def _policy_class(config: dict):
        if config["algo"] == "dqn":
            from stable_baselines3.dqn.policies import DQNPolicy, MultiInputPolicy

            return MultiInputPolicy if config.get("multi_input") else DQNPolicy
        from stable_baselines3.common.policies import ActorCriticPolicy, MultiInputActorCriticPolicy

        return MultiInputActorCriticPolicy if config.get("multi_input") else ActorCriticPolicy

    @classmethod
    def from_zip(cls, path: str | Path, device: str = "cpu") -> "SB3Driver":
        config, state = read_zip(path)
        return cls(config, state, device)

    def reset(self, n: int) -> None:
        pass

    def act(self, obs, state=None) -> np.ndarray:
        if self.cfg.get("channels_first"):
            obs = np.ascontiguousarray(np.moveaxis(obs, -1, 1))
        actions, _ = self.policy.predict(obs, deterministic=True)
        return actions

    # -- driver file --------------------------------------------------------------
    def config(self) -> dict:
        return dict(self.cfg)

    def state(self) -> dict:
        return {k: v.detach().cpu().clone() for k, v in self.policy.state_dict().items()}

    @classmethod
    def from_file(cls, config: dict, state: dict, device: str = "cpu") -> "SB3Driver":
        return cls(config, state, device)
