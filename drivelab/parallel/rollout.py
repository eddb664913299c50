"""Population rollouts: P individuals x E episodes as P*E cars in one World.

The networks run batched across individuals (on the CPU or a CUDA device): the parameters of a chunk of individuals
are stacked and the module is applied with ``torch.func.vmap(functional_call)`` - no
Python loop over individuals per step. Every chunk has the same number of
individuals (the last one padded), so an individual's actions, and so its fitness,
never depend on how the population was cut up between workers.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from torch.func import functional_call, vmap

from ..drivers.policy import TorchDriver
from ..envs.drive import DriveCore
from ..envs.loop import Step, drive_until_done
from ..models import MLP, build_model
from ..sim.bank import TrackBank
from .genome import FlatParams


@dataclass(frozen=True)
class PolicySpec:
    """What every individual of a population is: a model and what it sees and does."""

    model: dict
    obs_mode: str | tuple = "rays"
    action_mode: str = "steer"
    camera_shape: tuple = (80, 80)
    cameras: tuple = ("center",)
    output: str | None = None
    # a VBN model's reference frames (uint8 (R, C, H, W)), shared by every individual
    reference: np.ndarray | None = field(default=None, compare=False, repr=False)

    def driver(self, theta: np.ndarray | None = None) -> TorchDriver:
        """A driver for one individual (theta None: the model's own initialisation)."""
        obs = self.obs_mode if isinstance(self.obs_mode, str) else list(self.obs_mode)
        sd = None if theta is None else FlatParams(self.model).state_dict(theta)
        driver = TorchDriver(self.model, obs, self.action_mode, state_dict=sd, camera_shape=self.camera_shape,
                             cameras=self.cameras, output=self.output)
        if self.reference is not None:
            driver.model.set_reference(torch.from_numpy(self.reference))  # its statistics, for these weights
        return driver


@dataclass(frozen=True)
class RolloutTask:
    """The episodes every individual of a generation drives (common random numbers)."""

    style: str
    track_seeds: tuple[int, ...]  # one per episode
    episode_seeds: tuple[int, ...]  # the env seed of each episode (start position when random_start)
    max_steps: int
    reward: str = "cte"
    cte_limit: float | None = None
    random_start: bool = False
    target_speed: float | None = None
    termination: str = "terminate"  # "intervene": fixed-length episodes (benchmarks)

    @property
    def n_episodes(self) -> int:
        return len(self.track_seeds)


@dataclass
class RolloutResult:
    fitness: np.ndarray  # (P,) mean episode return; -inf for a failed individual
    steps: np.ndarray  # (P,) environment steps the individual drove, all episodes
    failed: np.ndarray  # (P,) bool: non-finite parameters or outputs
    returns: np.ndarray = field(repr=False, default=None)  # (P, E)
    obs_moments: tuple | None = field(repr=False, default=None)  # (count, sum, sum of squares) of vector inputs


class BatchedPolicy:
    """A stack of individuals of one :class:`PolicySpec`, applied as one batched call.

    ``bind(thetas)`` splits a chunk's parameters once per rollout and returns the
    forward function for that chunk: batched matrix products for an MLP (the fast path:
    no per-step tracing), ``vmap(functional_call)`` for any other module. A model with
    virtual batch normalization also gets each individual's statistics, measured once per
    rollout on the reference frames through its own weights (``statistics``).
    """

    def __init__(self, spec: PolicySpec, device: str = "cpu"):
        self.spec = spec
        self.driver = spec.driver().to(device)
        self.device = self.driver.device
        self.flat = FlatParams(spec.model)
        model = self.driver.model
        self.vbn = bool(getattr(model, "vbn", 0))
        # with VBN the steps run the network without it, each individual's statistics folded in
        net = build_model({**spec.model, "vbn": 0}).to(self.device) if self.vbn else model
        buffers = dict(net.named_buffers())

        def one(params, *inputs):
            return functional_call(net, (params, buffers), inputs)

        self._batched = vmap(one)
        self._mlp = isinstance(model, MLP)

    @property
    def dim(self) -> int:
        return self.flat.dim

    @torch.no_grad()
    def statistics(self, thetas: torch.Tensor) -> dict[str, torch.Tensor] | None:
        """Each individual's VBN statistics ({buffer name: (P, channels)}), measured on the
        reference frames through its own weights, one individual at a time (so they do not
        depend on the company it is computed in); None without VBN."""
        if not self.vbn:
            return None
        measure = _Statistics(self.driver.model)
        buffers = {f"model.{k}": v for k, v in self.driver.model.named_buffers()}
        each = [functional_call(measure, ({f"model.{k}": v for k, v in self.flat.split(theta).items()}, buffers), ())
                for theta in thetas]
        return {name: torch.stack([s[name] for s in each]) for name in each[0]}

    def bind(self, thetas: torch.Tensor, stats: dict[str, torch.Tensor] | None = None):
        """thetas (C, D) (and their VBN ``stats``) -> forward(inputs with leading dim C*E) ->
        raw outputs (C, E, K)."""
        c = thetas.shape[0]
        params = self.flat.split(thetas)
        if self.vbn:
            params = self.driver.model.fold(params, stats)
        if self._mlp:
            mean, scale = self.driver.model.in_mean, self.driver.model.in_scale
            layers = [(params[n].transpose(1, 2).contiguous(), params[n.replace("weight", "bias")].unsqueeze(1))
                      for n in self.flat.names if n.endswith("weight")]

            def forward(inputs):
                h = ((inputs[0] - mean) * scale).reshape(c, -1, inputs[0].shape[-1])
                for k, (w, b) in enumerate(layers):
                    h = torch.baddbmm(b, h, w)
                    if k < len(layers) - 1:
                        h = torch.tanh(h)
                return h
        else:
            def forward(inputs):
                return self._batched(params, *[x.reshape(c, x.shape[0] // c, *x.shape[1:]) for x in inputs])
        return torch.no_grad()(forward)


class _Statistics(torch.nn.Module):
    """A VBN model's ``reference_statistics()`` as a module call, so ``functional_call`` can
    measure them through an individual's weights."""

    def __init__(self, model: torch.nn.Module):
        super().__init__()
        self.model = model

    def forward(self):
        return self.model.reference_statistics()


def rollout(policy: BatchedPolicy, thetas: np.ndarray, task: RolloutTask, chunk: int,
            progress=None, bank: TrackBank | None = None, obs_moments: bool = False) -> RolloutResult:
    """Drive every individual (rows of ``thetas``) through the task's episodes.

    ``bank``: a TrackBank kept across generations, so tracks seen before cost nothing.
    ``obs_moments``: also sum the vector inputs the live cars saw (for normalisation).
    """
    thetas = np.asarray(thetas, dtype=np.float32)
    p, e = len(thetas), task.n_episodes
    if p == 0:
        return RolloutResult(np.zeros(0), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=bool), np.zeros((0, e)))
    n_chunks = -(-p // chunk)
    failed = np.zeros(n_chunks * chunk, dtype=bool)  # per individual, the padding's included (never driven)
    failed[:p] = ~np.isfinite(thetas).all(axis=1)
    if failed.any() or not thetas.flags.writeable:  # a copy: the caller's parameters stay as they are
        thetas = np.where(failed[:p, None], np.float32(0.0), thetas)
    theta_t = torch.from_numpy(thetas).to(policy.device)  # no copy on the CPU
    stats = policy.statistics(theta_t[:p])  # VBN: once per individual, not per step
    spec = policy.spec
    n = n_chunks * chunk * e
    core = DriveCore(n, task.style, obs_mode=spec.obs_mode if isinstance(spec.obs_mode, str) else list(spec.obs_mode),
                     action_mode=spec.action_mode, reward=task.reward, termination=task.termination,
                     camera_shape=spec.camera_shape, cameras=spec.cameras, tracks=sorted(set(task.track_seeds)),
                     max_episode_steps=task.max_steps, cte_limit=task.cte_limit, target_speed=task.target_speed,
                     random_start=task.random_start, bank=bank)
    episode = np.tile(np.arange(e), n_chunks * chunk)
    core.reset_cars(np.arange(n), [task.episode_seeds[j] for j in episode],
                    {"track_seed": [task.track_seeds[j] for j in episode]})
    owner = np.repeat(np.arange(n_chunks * chunk), e)
    returns = np.zeros(n)
    steps = np.zeros(n, dtype=np.int64)
    actions = np.zeros(n, dtype=np.int64) if spec.action_mode == "discrete" else \
        np.zeros((n, core.single_action_space.shape[0]), dtype=np.float32)
    moments = [0, 0.0, 0.0]
    groups: list = []  # per batched call: its cars (``chunk`` individuals'), how many drive, their index, forward

    def pack(individuals: np.ndarray) -> None:
        """Batch these individuals ``chunk`` at a time (the last group padded with its last
        individual, computed and never driven), so no call computes a finished chunk's cars."""
        groups.clear()
        for k in range(0, len(individuals), chunk):
            real = individuals[k:k + chunk]
            who = np.concatenate([real, np.repeat(real[-1:], chunk - len(real))])
            cars = (who[:, None] * e + np.arange(e)[None, :]).ravel()
            index = torch.from_numpy(who).to(policy.device)
            # consecutive individuals are a view of the parameters; others are gathered
            params = theta_t[who[0]:who[0] + chunk] if np.array_equal(who, np.arange(who[0], who[0] + chunk)) \
                else theta_t[index]
            groups.append((cars, len(real) * e, torch.from_numpy(cars).to(policy.device),
                           policy.bind(params, None if stats is None else {n: v[index] for n, v in stats.items()})))

    pack(np.arange(p))  # the last group padded with the last individual (its outputs unused)

    def act(obs, live):
        """Every group's networks at once; a diverged individual's cars all stop (it failed).
        When the individuals still driving fit in fewer groups, they are packed again."""
        driving = np.flatnonzero(live.reshape(-1, e).any(axis=1))
        if -(-len(driving) // chunk) < len(groups):
            pack(driving)
        inputs = [x.to(policy.device, non_blocking=True) for x in policy.driver.inputs(obs)]  # once per step
        if obs_moments:
            seen = inputs[-1][torch.from_numpy(live).to(policy.device)].double().cpu()
            moments[:] = [moments[0] + len(seen), moments[1] + seen.sum(0), moments[2] + (seen * seen).sum(0)]
        for cars, real, index, forward in groups:
            if not live[cars[:real]].any():
                continue
            out = forward([x.index_select(0, index) for x in inputs])
            out = out.reshape(len(cars), -1)[:real].cpu().numpy()
            rows = cars[:real]
            bad = ~np.isfinite(out).all(axis=1) & live[rows]
            if bad.any():
                failed[np.unique(owner[rows][bad])] = True
                out = np.nan_to_num(out, nan=0.0, posinf=0.0, neginf=0.0)
            actions[rows] = policy.driver.actions(out)
        live &= ~failed[owner]
        return actions

    def on_step(s: Step):
        returns[s.live] += s.rewards[s.live]
        steps[s.live] += 1
        if progress is not None:
            progress(int((s.live & ~s.ended).sum()))

    # padding individuals are computed, never driven
    drive_until_done(core, act, on_step=on_step, live=~failed[owner] & (owner < p), observe_live_only=True)
    per = returns.reshape(-1, e)[:p]
    fit = per.mean(axis=1)
    fit[failed[:p]] = -np.inf
    return RolloutResult(fit, steps.reshape(-1, e)[:p].sum(axis=1), failed[:p].copy(), per,
                         (moments[0], np.asarray(moments[1]), np.asarray(moments[2])) if obs_moments else None)

