"""Double DQN (van Hasselt et al. 2016), the neuroevolution study's baseline after Felix Yu's Donkey DDQN.

The loop, top to bottom as CleanRL's ``dqn_atari.py``:

    for every vector step of num_envs cars:
        epsilon-greedy actions (epsilon linear from eps_start to eps_end over eps_steps)
        step the native vector env; store (obs, action, reward, terminated) in the replay ring
        after learning_starts transitions, every train_every steps:
            sample a batch; a* = argmax_a Q_online(s', a)          # the online net picks
            y = r + gamma * (1 - terminated) * Q_target(s', a*)     # the target net scores
            minimise mse (or huber) of Q_online(s, a) - y with Adam
        sync the target net every episode of car 0, or every target_sync steps
        every selection.every steps: greedy selection episodes (val tracks); keep the best

The replay ring stores each car's observations once: frame t is transition t's state
and transition t-1's next state, in uint8 for cameras. A car's step that only reset it
(gymnasium's NEXT_STEP autoreset ignores that action) is stored but never sampled.
Truncated episodes bootstrap (their next state is the last observation), terminated
ones do not.

Presets: ``seed001`` - the neuroevolution study's CNN on 80x80x3 RGB (``frame_stack: 4`` with
``grey: true`` gives Felix Yu's 80x80x4 stacked grey), 15 steering bins with the speed
held, replay 10,000, batch 64, learning after 100 transitions, gamma 0.99, epsilon
1.0 -> 0.02 over 10,000 steps, Adam 1e-4, target synced every episode, MSE; ``rays`` -
an MLP 16-64-64-15 on rays + proprio (inputs scaled by fixed, documented moments), 8
cars, replay 100,000, one update per 16 steps, target synced every 1,000 steps, epsilon
over 50,000 steps, Adam 3e-4, 3 M steps: a run of about 8 minutes on 2 cores (at 1 M
steps its greedy validation return was still rising).

Checkpoints (every ``checkpoint_every`` steps or ``checkpoint_minutes`` of training, whichever
comes first, and at the end) hold the networks, the optimiser, the counters, the generators,
the replay ring and the env itself with the episodes in flight, so a run stopped and resumed
gives the numbers of the uninterrupted one, wherever it checkpointed (a checkpoint made
before the env was kept in it restarts the episodes in flight from fresh resets).
"""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
import torch
from pydantic import Field, model_validator
from torch import nn

from ..drivers.policy import TorchDriver
from ..drivers.preprocess import grey
from ..envs.drive import DriveVectorEnv
from ..envs.loop import Step, drive_until_done
from ..models import build_model, resolve_device
from ..sim import auto_threads
from .base import Budget, LearnerConfig, Selection, Trained, begin
from .settings import ModelSpec, RewardName, StyleName, setting
from .rundir import RunDirError

class Config(LearnerConfig):
    """Every setting of a DDQN run (``config.yaml`` holds exactly this)."""

    method: Literal["ddqn"] = "ddqn"
    preset: str = "seed001"
    model: ModelSpec
    obs_mode: str | list[str] = "camera"
    camera_shape: list[int] = [80, 80]
    frame_stack: int = Field(1, ge=1, description="frames stacked on channels (Felix Yu: 4)")
    grey: bool = Field(False, description="grey frames (Felix Yu); RGB otherwise (the neuroevolution study)")
    # episodes
    style: StyleName = "road"
    reward: RewardName = setting("cte", "training reward (cte is Eq. 1, cte_delta Eq. 2)", flag=True)
    episode_steps: int = Field(1200, ge=1)
    cte_limit: float | None = 1.75
    random_start: bool = False
    num_envs: int = setting(1, "cars collecting at once (one World)", flag=True, ge=1)
    # DQN
    buffer_size: int = Field(10_000, ge=2)
    batch_size: int = Field(64, ge=1)
    learning_starts: int = Field(100, ge=1, description="transitions before the first update")
    gamma: float = Field(0.99, ge=0.0, le=1.0)
    lr: float = setting(1e-4, "Adam learning rate", flag=True, gt=0.0)
    eps_start: float = Field(1.0, ge=0.0, le=1.0)
    eps_end: float = Field(0.02, ge=0.0, le=1.0)
    eps_steps: int = Field(10_000, ge=1, description="environment steps of the linear epsilon decay")
    target_sync: Literal["episode"] | int = setting("episode", "target network sync: 'episode' (car 0's) or every K "
                                                               "steps", flag=True)
    loss: Literal["mse", "huber"] = setting("mse", "TD loss", flag=True)
    train_every: int = Field(1, ge=1, description="vector steps between updates")
    grad_clip: float | None = Field(10.0, description="max gradient norm (None: no clipping)")
    # budget, validation, checkpoints
    budget_steps: int | None = setting(None, "environment steps to spend", flag=True, resumable=True, ge=1)
    selection: Selection = Field(Selection(), description="greedy selection episodes (learn.base.Selection); "
                                                          "every 20,000 steps unless it says")
    checkpoint_every: int = Field(20_000, ge=1, description="environment steps between checkpoints")
    checkpoint_minutes: float = Field(10.0, gt=0, description="a checkpoint also after this many minutes of "
                                                              "training since the last (a stopped camera run, "
                                                              "a few steps a second, loses at most that)")
    SELECT_EVERY: ClassVar[int] = 20_000  # environment steps between selections when selection.every does not say


    @model_validator(mode="after")
    def _checks(self):
        if self.budget_steps is None and self.budget_minutes is None:
            raise ValueError("give a budget: budget_steps and/or budget_minutes")
        if isinstance(self.target_sync, int) and self.target_sync < 1:
            raise ValueError(f"target_sync must be 'episode' or a positive number of steps, got {self.target_sync}")
        if self.batch_size > self.buffer_size:
            raise ValueError(f"batch_size {self.batch_size} exceeds buffer_size {self.buffer_size}")
        if self.model.kwargs.get("vbn"):
            raise ValueError("model.vbn: virtual batch normalization is for the neuroevolution methods "
                             "(its statistics are measured once per network, not per gradient step)")
        return self

    @property
    def channels(self) -> int:
        return (1 if self.grey else 3) * self.frame_stack

    def model_spec(self) -> dict:
        if self.model.name == "mlp":
            return self.model.spec()
        return {**self.model.spec(), "channels": self.channels}


# -- observations ---------------------------------------------------------------------
class Frames:
    """Env observations -> the network's uint8/float32 input, with grey and stacking."""

    def __init__(self, config: Config):
        self.c = config
        self.camera = config.obs_mode == "camera"
        self.stack = None

    def reset(self, obs):
        x = self._one(obs)
        if self.c.frame_stack > 1:
            self.stack = np.repeat(x[:, None], self.c.frame_stack, axis=1)
        return self.current(x)

    def step(self, obs, fresh=None):
        """The next input; cars in ``fresh`` were just reset and start a new stack."""
        x = self._one(obs)
        if self.c.frame_stack > 1:
            self.stack = np.concatenate([self.stack[:, 1:], x[:, None]], axis=1)
            if fresh is not None and fresh.any():
                self.stack[fresh] = x[fresh, None]
        return self.current(x)

    def current(self, x):
        if self.c.frame_stack == 1:
            return x
        s = self.stack  # (N, k, H, W, c) -> (N, H, W, k * c)
        return np.concatenate([s[:, i] for i in range(s.shape[1])], axis=-1)

    def _one(self, obs) -> np.ndarray:
        if self.camera:
            return grey(obs) if self.c.grey else obs
        if not isinstance(obs, dict):  # one vector mode
            return np.asarray(obs, np.float32)
        return np.concatenate([np.asarray(obs[m], np.float32) for m in self.c.obs_mode], axis=1)


def to_input(x: np.ndarray, device) -> torch.Tensor:
    t = torch.from_numpy(x).to(device)
    if t.dtype == torch.uint8:  # (N, H, W, C) frames -> (N, C, H, W) in [0, 1]
        return t.permute(0, 3, 1, 2).float().div_(255.0)
    return t


class Replay:
    """A ring of ``size // num_envs`` steps per car; frames stored once (see module doc)."""

    def __init__(self, size: int, num_envs: int, obs_shape, obs_dtype):
        self.cap = max(2, size // num_envs)
        self.n = num_envs
        self.obs = np.zeros((self.cap, num_envs, *obs_shape), dtype=obs_dtype)
        self.actions = np.zeros((self.cap, num_envs), dtype=np.int64)
        self.rewards = np.zeros((self.cap, num_envs), dtype=np.float32)
        self.terminated = np.zeros((self.cap, num_envs), dtype=bool)
        self.valid = np.zeros((self.cap, num_envs), dtype=bool)  # a real transition (not an autoreset step)
        self.pos = 0  # where the next step's observation goes
        self.filled = 0

    def add_obs(self, obs) -> None:
        self.obs[self.pos] = obs

    def add_step(self, actions, rewards, terminated, valid) -> None:
        p = self.pos
        self.actions[p], self.rewards[p], self.terminated[p], self.valid[p] = actions, rewards, terminated, valid
        self.pos = (p + 1) % self.cap
        self.filled = min(self.filled + 1, self.cap)
        self.valid[self.pos] = False  # the slot about to be overwritten has no next frame any more

    def transitions(self) -> int:
        return int(self.valid.sum())

    def sample(self, rng: np.random.Generator, batch: int):
        # steps with their next frame already stored: all filled slots but the newest
        newest = (self.pos - 1) % self.cap
        while True:
            t = rng.integers(0, self.filled, size=4 * batch)
            e = rng.integers(0, self.n, size=4 * batch)
            keep = self.valid[t, e] & (t != newest)
            if keep.sum() >= batch:
                t, e = t[keep][:batch], e[keep][:batch]
                nxt = (t + 1) % self.cap
                return (self.obs[t, e], self.actions[t, e], self.rewards[t, e], self.terminated[t, e],
                        self.obs[nxt, e])

    def state(self) -> dict:
        return {k: getattr(self, k) for k in ("obs", "actions", "rewards", "terminated", "valid", "pos", "filled")}

    def load(self, state: dict) -> None:
        for k, v in state.items():
            setattr(self, k, v)


# -- the loop -------------------------------------------------------------------------
def make_env(config: Config, n: int, tracks, episode_steps: int, random_start: bool, reward: str) -> DriveVectorEnv:
    return DriveVectorEnv(n, style=config.style, obs_mode=config.obs_mode, action_mode="discrete", reward=reward,
                          termination="terminate", camera_shape=tuple(config.camera_shape), tracks=tracks,
                          max_episode_steps=episode_steps, cte_limit=config.cte_limit, random_start=random_start)


def adam(params, lr: float) -> torch.optim.Adam:
    """Adam fused into one kernel where torch has it for the device (CPU from torch 2.4): the
    the neuroevolution study's CNN's update takes 1.3 ms instead of 6 on 2 cores. A resumed run steps with it
    too, whichever Adam its checkpoint was made with (the same arithmetic, other rounding)."""
    params = list(params)
    try:
        return torch.optim.Adam(params, lr=lr, fused=True)
    except (RuntimeError, TypeError, ValueError):
        return torch.optim.Adam(params, lr=lr)


def restore_adam(opt: torch.optim.Adam, saved: dict) -> None:
    """Load a checkpoint's Adam state into ``opt`` (from ``adam``), keeping ``opt``'s kernel
    and its params' memory layout: the loaded groups name the Adam the checkpoint was made
    with, and moments in another layout than their params make every step 2.4x slower."""
    fused = opt.defaults.get("fused")
    opt.load_state_dict(saved)
    for group in opt.param_groups:
        group["fused"] = fused
    for p, st in opt.state.items():
        for k, v in st.items():
            if torch.is_tensor(v) and v.shape == p.shape:
                st[k] = torch.empty_like(p).copy_(v)


def epsilon(config: Config, step: int) -> float:
    frac = min(1.0, step / config.eps_steps)
    return config.eps_start + frac * (config.eps_end - config.eps_start)


def greedy_validation(config: Config, q: nn.Module, device) -> float:
    """Mean return of the greedy policy on the selection episodes (``config.selection``:
    fixed tracks from their start, the selection reward - by default the training one)."""
    sel = config.selection
    tracks = sel.track_seeds(config.style)
    core = make_env(config, len(tracks), list(tracks), sel.steps, False, sel.reward_of(config)).core
    core.reset_cars(np.arange(len(tracks)), list(range(len(tracks))), {"track_seed": list(tracks)})
    frames = Frames(config)
    total = np.zeros(len(tracks))
    x = None

    def act(obs, live):
        nonlocal x
        x = frames.reset(obs) if x is None else frames.step(obs)
        return q(to_input(x, device)).argmax(dim=1).cpu().numpy()

    def on_step(s: Step):
        total[s.live] += s.rewards[s.live]

    with torch.no_grad():
        drive_until_done(core, act, on_step=on_step)
    return float(total.mean())


@torch.no_grad()
def double_dqn_targets(q: nn.Module, target: nn.Module, r, terminated, s2, gamma: float) -> torch.Tensor:
    """y = r + gamma (1 - terminated) Q_target(s', argmax_a Q_online(s', a)): the online
    network picks the next action, the target network scores it (van Hasselt et al.)."""
    best_next = q(s2).argmax(dim=1, keepdim=True)
    return r + gamma * (1.0 - terminated) * target(s2).gather(1, best_next).squeeze(1)


def train(config: Config, run_dir, resume: bool, progress, log) -> Trained:
    device = resolve_device(config.device)
    torch.manual_seed(config.seed)
    # channels_last: the frames arrive as (N, H, W, C), and the convolutions run about 10 % faster so
    q = build_model(config.model_spec()).to(device=device, memory_format=torch.channels_last)
    target = build_model(config.model_spec()).to(device=device, memory_format=torch.channels_last)
    target.load_state_dict(q.state_dict())
    opt = adam(q.parameters(), config.lr)
    rng = np.random.default_rng([config.seed, 7])
    env = make_env(config, config.num_envs, f"{config.style}/train", config.episode_steps, config.random_start,
                   config.reward)
    n_actions = int(env.single_action_space.n)  # the steering bins, from the env's Discrete space
    frames = Frames(config)
    step = updates = episodes = 0
    best_val, best_state, last_eval, last_ck = -np.inf, None, 0, 0
    ep_return = np.zeros(config.num_envs)
    recent: list[float] = []
    loss_sum = loss_n = 0
    obs, _ = env.reset(seed=config.seed)
    x = frames.reset(obs)
    replay = Replay(config.buffer_size, config.num_envs, x.shape[1:], x.dtype)
    ck = begin(run_dir, config, resume, covers=lambda row, ck: row["steps"] <= ck["step"])
    budget = Budget(config.budget_minutes, 0.0 if ck is None else ck["elapsed"], steps=config.budget_steps)
    if ck is not None:
        q.load_state_dict(ck["q"])
        target.load_state_dict(ck["target"])
        restore_adam(opt, ck["optimizer"])
        replay.load(ck["replay"])
        rng.bit_generator.state = ck["rng"]
        step, updates, episodes = ck["step"], ck["updates"], ck["episodes"]
        best_val, best_state, last_eval = ck["best_val"], ck["best_state"], ck["last_eval"]
        last_ck = step
    autoreset = np.zeros(config.num_envs, dtype=bool)  # cars whose next step only resets them
    learning = False
    if ck is not None and "env" in ck:  # the episodes in flight go on where they were
        env, x, frames.stack, autoreset = ck["env"], ck["x"], ck["stack"], ck["autoreset"]
        ep_return, recent, loss_sum, loss_n, learning = (ck["ep_return"], ck["recent"], ck["loss_sum"], ck["loss_n"],
                                                         ck["learning"])
    elif ck is not None:  # a checkpoint without the env's state restarts them (module doc)
        obs, _ = env.reset(seed=config.seed + step)
        x = frames.reset(obs)
    huber = config.loss == "huber"
    last_ck_s = budget.elapsed
    # the training time at the last metrics row, so a resumed run's first rate spans that row's steps
    elapsed_at_row = budget.elapsed if ck is None else ck.get("elapsed_at_row", budget.elapsed)

    def checkpoint():
        run_dir.save_checkpoint({"q": q.state_dict(), "target": target.state_dict(),
                                 "optimizer": opt.state_dict(), "replay": replay.state(), "rng": rng.bit_generator.state,
                                 "step": step, "updates": updates, "episodes": episodes, "elapsed": budget.elapsed,
                                 "best_val": best_val, "best_state": best_state, "last_eval": last_eval,
                                 # the env and the loop's running state, so a resumed run is the uninterrupted one
                                 "env": env, "x": x, "stack": frames.stack, "autoreset": autoreset,
                                 "ep_return": ep_return, "recent": recent, "loss_sum": loss_sum, "loss_n": loss_n,
                                 "learning": learning, "elapsed_at_row": elapsed_at_row},
                                compress=True)  # replay frames and track tiles shrink: 425 MB to 116 MB

    while not budget.spent(step):
        budget.lap()
        if not config.threads:  # torch's threads spin and stall on a busy machine: idle cores only
            n = auto_threads()
            if torch.get_num_threads() != n:
                torch.set_num_threads(n)
        # act: epsilon-greedy on the online network
        eps = epsilon(config, step)
        with torch.no_grad():
            greedy = q(to_input(x, device)).argmax(dim=1).cpu().numpy()
        explore = rng.random(config.num_envs) < eps
        actions = np.where(explore, rng.integers(0, n_actions, size=config.num_envs), greedy)
        replay.add_obs(x)
        obs, rewards, term, trunc, _ = env.step(actions)
        real = ~autoreset  # a step that only reset a car is no transition
        replay.add_step(actions, rewards, term, real)
        x = frames.step(obs, fresh=autoreset)
        ep_return += np.where(real, rewards, 0.0)
        done = (term | trunc) & real
        for i in np.flatnonzero(done):
            recent = (recent + [float(ep_return[i])])[-20:]
            episodes += 1
            ep_return[i] = 0.0
        autoreset = done
        step += config.num_envs
        # learn: the online net picks the next action, the target net scores it
        learning = learning or replay.transitions() >= config.learning_starts  # counted until it starts
        if learning and (step // config.num_envs) % config.train_every == 0:
            s_, a, r, d, s2 = replay.sample(rng, config.batch_size)
            s_, s2 = to_input(s_, device), to_input(s2, device)
            a, r = torch.from_numpy(a).to(device), torch.from_numpy(r).to(device)
            d = torch.from_numpy(d.astype(np.float32)).to(device)
            y = double_dqn_targets(q, target, r, d, s2, config.gamma)
            pred = q(s_).gather(1, a[:, None]).squeeze(1)
            loss = nn.functional.smooth_l1_loss(pred, y) if huber else nn.functional.mse_loss(pred, y)
            opt.zero_grad()
            loss.backward()
            if config.grad_clip:
                nn.utils.clip_grad_norm_(q.parameters(), config.grad_clip)
            opt.step()
            updates += 1
            loss_sum += loss.item()
            loss_n += 1
        if (config.target_sync == "episode" and done[0]) or \
                (isinstance(config.target_sync, int) and step % config.target_sync < config.num_envs):
            target.load_state_dict(q.state_dict())
        budget.stop()
        # validate, log, checkpoint (their time is not training time)
        if config.selection.due(step, last_eval, budget.spent(step), default_every=config.SELECT_EVERY):
            val = greedy_validation(config, q, device)
            if val > best_val:
                best_val, best_state = val, {k: v.detach().cpu().clone() for k, v in q.state_dict().items()}
            row = {"steps": step, "updates": updates, "episodes": episodes, "elapsed_s": round(budget.elapsed, 2),
                   "epsilon": round(eps, 4), "loss": loss_sum / loss_n if loss_n else None,
                   "return_recent": float(np.mean(recent)) if recent else None, "val": val, "val_best": best_val,
                   "steps_per_s": round((step - last_eval) / max(budget.elapsed - elapsed_at_row, 1e-9), 1)}
            loss_sum = loss_n = 0
            last_eval, elapsed_at_row = step, budget.elapsed
            run_dir.log(row)
            log(f"{step:,} steps: eps {eps:.2f}  loss {_num(row['loss'], 4)}  return {_num(row['return_recent'])}  "
                f"val {val:.1f} (best {best_val:.1f})  {row['steps_per_s']:,.0f} steps/s")
        if (step - last_ck >= config.checkpoint_every or budget.now() - last_ck_s >= 60.0 * config.checkpoint_minutes
                or budget.spent(step)):
            checkpoint()
            last_ck, last_ck_s = step, budget.now()
        progress(step, config.budget_steps, f"eps {eps:.2f}  return {_num(np.mean(recent) if recent else None)}  "
                                            f"val best {_num(best_val if best_state is not None else None)}")
    if best_state is None:
        raise RunDirError(f"{run_dir.path}: the budget was spent before the first validation")
    obs_mode = config.obs_mode if isinstance(config.obs_mode, str) else list(config.obs_mode)
    driver = TorchDriver(config.model_spec(), obs_mode, "discrete", state_dict=best_state,
                         camera_shape=tuple(config.camera_shape), output="argmax", memory=(config.frame_stack, 1),
                         grey=config.grey, device=config.device)
    summary = {"steps": step, "updates": updates, "episodes": episodes, "train_s": round(budget.elapsed, 2),
               "budget": {"steps": config.budget_steps, "minutes": config.budget_minutes}, "best_val": best_val}
    return Trained(config, driver, summary, ("steps", "environment steps"),
                   [("return per episode (training reward)", [("return_recent", "last 20 episodes")]),
                    (f"greedy selection return ({config.selection.reward_of(config)}, "
                     f"{config.selection.tracks or config.style + '/val'})", [("val", "current"), ("val_best", "best (kept)")])],
                   f"ddqn on preset {config.preset} (seed {config.seed})")


def _num(x, digits: int = 1) -> str:
    return "-" if x is None else f"{x:.{digits}f}"
