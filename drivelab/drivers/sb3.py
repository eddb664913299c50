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


def read_zip(path: str | Path, obs_mode: str | None = None) -> tuple[dict, dict]:
    """(config, state dict) of an SB3 model file, from its plain parts only; ``obs_mode``
    names a vector observation's layout where its bounds do not (rays, proprio, state)."""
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
    policy = _policy_name(data.get("policy_class", {}), algo, path)
    # SB3 pickles policy_kwargs whole when a value is a class, and writes each entry beside it
    # as JSON or as the class's text ("<class 'torch.nn.modules.activation.ReLU'>"): read those.
    # The optimizer only trains, and predicting never needs it (a default A2C names RMSprop).
    kwargs = {k: v for k, v in (data.get("policy_kwargs", {}) or {}).items()
              if not k.startswith(":") and k not in TRAINING_ONLY}
    for k, v in kwargs.items():
        kwargs[k] = _torch_class(v, k, path) if k in CLASS_SETTINGS else _plain(v, f"policy_kwargs.{k}", path)
    obs = data.get("observation_space", {})
    act = data.get("action_space", {})
    cfg = {"algo": algo, "policy": policy, "policy_kwargs": kwargs, **_obs_config(obs, path, obs_mode),
           **_action_config(act, path)}
    return cfg, state


# SB3's built-in policy classes by the name its file gives them ("<function NAME.__init__ ...>")
POLICIES = {"dqn": {"DQNPolicy": "mlp", "CnnPolicy": "cnn", "MultiInputPolicy": "multi_input"},
            "actor_critic": {"ActorCriticPolicy": "mlp", "ActorCriticCnnPolicy": "cnn",
                             "MultiInputActorCriticPolicy": "multi_input"}}


def _policy_name(entry: dict, algo: str, path) -> str:
    m = re.match(r"^<function (\w+)\.__init__", str(entry.get("__init__", "")))
    if m is None or m.group(1) not in POLICIES[algo]:
        raise SB3Error(f"{path}: policy class {m.group(1) if m else '(unreadable)'}; this loader rebuilds SB3's "
                       f"{', '.join(POLICIES[algo])} - load it with SB3 itself if you trust the file")
    return m.group(1)


BOX_TEXT = re.compile(r"'([^']+)':\s*Box\((.*?),\s*\(([\d,\s]*)\),\s*(\w+)\)")


def _obs_config(obs: dict, path, obs_mode: str | None = None) -> dict:
    """drivelab's obs settings for a saved observation space: a Dict's keys are obs modes;
    a 3-d uint8 Box is the camera; a vector is rays, proprio or state by its bounds (or
    ``obs_mode`` when the bounds match none of drivelab's, or several)."""
    kind = obs.get(":type:", "")
    if "Dict" in kind:
        spaces = obs.get("spaces")
        if isinstance(spaces, dict):  # older SB3: one JSON entry per key
            parts = {k: _space_shape(v, f"observation space {k!r}", path) for k, v in spaces.items()}
        else:  # SB3 2.x: the Dict's text, "{'camera': Box(0, 255, (3, 36, 36), uint8), ...}"
            parts = {k: [int(x) for x in dims.replace(",", " ").split()]
                     for k, _, dims, _ in BOX_TEXT.findall(str(spaces or ""))}
        if not parts:
            raise SB3Error(f"{path}: a Dict observation space whose keys are not readable")
        cams = [k for k in parts if k == "camera" or k.startswith("camera_")]
        unknown = [k for k in parts if k not in cams and k not in ("rays", "proprio", "state")]
        if unknown:
            raise SB3Error(f"{path}: observation key {unknown[0]!r} is none of drivelab's (camera, rays, proprio, state)")
        cfg = {"obs_mode": list(dict.fromkeys("camera" if k in cams else k for k in parts)), "multi_input": True}
        if cams:
            cfg.update(_camera_config(parts[cams[0]]))
            if cams != ["camera"]:
                cfg["cameras"] = [k[len("camera_"):] for k in cams]
        if "rays" in parts:
            cfg["n_rays"] = parts["rays"][0]
        return cfg
    shape = _space_shape(obs, "observation space", path)
    if len(shape) == 3:
        return {"obs_mode": "camera", **_camera_config(shape), "multi_input": False}
    n = shape[0]
    bounds = [_vector(obs.get("low")), _vector(obs.get("high"))]
    fits = [m for m in ("rays", "proprio", "state") if _fits(m, n, bounds)]
    if obs_mode is not None:
        if obs_mode not in ("rays", "proprio", "state") or (obs_mode != "rays" and n != _SIZES[obs_mode]):
            raise SB3Error(f"{path}: obs_mode {obs_mode!r} cannot read a ({n},) observation (rays: any length, "
                           f"proprio: {_SIZES['proprio']}, state: {_SIZES['state']})")
        mode = obs_mode
    elif len(fits) == 1:
        mode = fits[0]
    else:
        raise SB3Error(f"{path}: a ({n},) observation in [{_span(bounds[0])}, {_span(bounds[1])}]: its bounds "
                       + (f"are drivelab's for {' and for '.join(fits)}" if fits else
                          "match none of drivelab's vector spaces (rays in [0, 1], proprio, state)")
                       + "; say what it observes with obs_mode (--obs-mode rays | proprio | state)")
    return {"obs_mode": mode, "n_rays": n if mode == "rays" else 12, "multi_input": False}


_SIZES = {"proprio": len(PROPRIO_FIELDS), "state": len(STATE_FIELDS)}


def _camera_config(shape: list[int]) -> dict:
    channels_first = shape[0] == 3 and shape[2] != 3  # SB3 transposes images to (3, H, W)
    return {"camera_shape": shape[1:] if channels_first else shape[:2], "channels_first": channels_first}


def _vector(text) -> np.ndarray | None:
    """A Box bound from SB3's text of it ("[0. 0. 1.]"), None when unreadable."""
    try:
        return np.array(str(text).strip("[]").split(), dtype=np.float64)
    except ValueError:
        return None


def _span(v: np.ndarray | None) -> str:
    return "?" if v is None or not len(v) else (f"{v.min():g}" if v.min() == v.max() else f"{v.min():g}..{v.max():g}")


def _fits(mode: str, n: int, bounds: list) -> bool:
    """Whether drivelab's own space for ``mode`` has n values and these bounds."""
    if mode != "rays" and n != _SIZES[mode]:
        return False
    if any(b is None or len(b) != n for b in bounds):
        return False
    from ..envs.drive import DriveCore

    space = DriveCore(1, "road", obs_mode=mode, n_rays=n if mode == "rays" else 12).single_observation_space
    return bool(np.allclose(space.low, bounds[0], rtol=1e-5) and np.allclose(space.high, bounds[1], rtol=1e-5))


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
        if "cameras" in config:
            self.cameras = tuple(config["cameras"])
        if "rays" in ([self.obs_mode] if isinstance(self.obs_mode, str) else self.obs_mode):
            self.n_rays = int(config.get("n_rays", 12))
        core = DriveCore(1, "road", obs_mode=self.obs_mode, action_mode=self.action_mode,
                         camera_shape=getattr(self, "camera_shape", (80, 80)), n_rays=config.get("n_rays", 12),
                         cameras=getattr(self, "cameras", ("center",)))
        obs_space = core.single_observation_space
        if config.get("channels_first"):  # the space SB3 trained on: images transposed to (3, H, W)
            from gymnasium import spaces

            h, w = self.camera_shape
            image = spaces.Box(0, 255, (3, h, w), dtype=np.uint8)
            obs_space = (spaces.Dict({k: image if k.startswith("camera") else v for k, v in obs_space.spaces.items()})
                         if isinstance(obs_space, spaces.Dict) else image)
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
        import importlib

        name = config.get("policy")  # driver files from before the name was kept: MLP or multi-input
        if name is None:
            name = {"dqn": ("DQNPolicy", "MultiInputPolicy"),
                    "actor_critic": ("ActorCriticPolicy", "MultiInputActorCriticPolicy")}[config["algo"]][
                bool(config.get("multi_input"))]
        module = "stable_baselines3.dqn.policies" if config["algo"] == "dqn" else "stable_baselines3.common.policies"
        return getattr(importlib.import_module(module), name)

    @classmethod
    def from_zip(cls, path: str | Path, device: str = "cpu", obs_mode: str | None = None) -> "SB3Driver":
        config, state = read_zip(path, obs_mode)
        return cls(config, state, device)

    def reset(self, n: int) -> None:
        pass

    def act(self, obs, state=None) -> np.ndarray:
        if self.cfg.get("channels_first"):
            chw = lambda x: np.ascontiguousarray(np.moveaxis(x, -1, 1))  # noqa: E731
            obs = ({k: chw(v) if k.startswith("camera") else v for k, v in obs.items()} if isinstance(obs, dict)
                   else chw(obs))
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
