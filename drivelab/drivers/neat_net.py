"""NEAT genomes as padded arrays, activated for a whole population at once (numba).

:func:`compile_genomes` turns neat-python genomes into one flat layout (in the spirit
of TensorNEAT): per genome, its node evaluations in neat-python's own feed-forward
order (taken from ``neat.nn.FeedForwardNetwork.create``, so the same nodes, links and
order), each with its value slot, activation code, bias and response, and its incoming
links as (source slot, weight). Slots 0-14 are the inputs (keys -1..-15), 15-18 the
outputs (keys 0..3), then the hidden nodes. :func:`activate` evaluates every car's
genome in one parallel kernel; it sums the links in the same order as neat-python and
uses the same activation formulas, so its outputs equal ``FeedForwardNetwork.activate``
exactly (a test holds it to that for random genomes of every shape the config allows).

Supported: ``feed_forward = True`` (a recurrent config is refused), aggregation ``sum``,
activations sigmoid, tanh, relu, identity, clamped, sin, gauss, elu, lelu, selu and
softplus (neat-python's built-ins but ``abs``, ``hat``, ``square``, ``cube``, ``exp``,
``log``, ``inv`` - refused with the list).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from ..sim import parallel_kernel

ACTIVATIONS = ("sigmoid", "tanh", "relu", "identity", "clamped", "sin", "gauss", "elu", "lelu", "selu", "softplus")
N_IN, N_OUT = 15, 4


@dataclass
class CompiledPopulation:
    node_ptr: np.ndarray  # (G + 1,) node evaluations of genome g: node_ptr[g]:node_ptr[g+1]
    node_slot: np.ndarray
    node_act: np.ndarray
    node_bias: np.ndarray
    node_resp: np.ndarray
    link_ptr: np.ndarray  # (K + 1,) links of node evaluation k
    link_src: np.ndarray
    link_w: np.ndarray
    n_slots: int

    def to_state(self) -> dict:
        return {k: getattr(self, k) for k in ("node_ptr", "node_slot", "node_act", "node_bias", "node_resp",
                                               "link_ptr", "link_src", "link_w")}


def check_config(config) -> None:
    gc = config.genome_config
    if not gc.feed_forward:
        raise ValueError("NEAT config: feed_forward = False allows recurrent connections, which the batched "
                         "evaluator does not run; set feed_forward = True")
    if (gc.num_inputs, gc.num_outputs) != (N_IN, N_OUT):
        raise ValueError(f"NEAT config: num_inputs = {gc.num_inputs}, num_outputs = {gc.num_outputs}; drivelab's "
                         f"driving networks take {N_IN} inputs (12 rays, forward and lateral speed, acceleration) "
                         f"and give {N_OUT} outputs (gas, reverse, left, right)")
    acts = set(gc.activation_options) | {gc.activation_default}
    bad = sorted(a for a in acts if a not in ACTIVATIONS)
    if bad:
        raise ValueError(f"NEAT config: activation {', '.join(bad)} not supported by the batched evaluator; "
                         f"use {', '.join(ACTIVATIONS)}")
    aggs = set(gc.aggregation_options) | {gc.aggregation_default}
    if aggs != {"sum"}:
        raise ValueError(f"NEAT config: aggregation {', '.join(sorted(aggs - {'sum'}))} not supported; use sum")


def compile_genomes(genomes, config) -> CompiledPopulation:
    import neat

    gc = config.genome_config
    act_code = {id(gc.activation_defs.get(name)): ACTIVATIONS.index(name) for name in ACTIVATIONS
                if gc.activation_defs.get(name) is not None}
    node_ptr, slot, act, bias, resp, link_ptr, src, w = [0], [], [], [], [], [0], [], []
    n_slots = N_IN + N_OUT
    for genome in genomes:
        net = neat.nn.FeedForwardNetwork.create(genome, config)
        slots = {key: -key - 1 for key in gc.input_keys}
        slots.update({key: N_IN + key for key in gc.output_keys})
        for node, fn, _agg, b, r, links in net.node_evals:
            if node not in slots:
                slots[node] = len(slots)
        n_slots = max(n_slots, len(slots))
        for node, fn, _agg, b, r, links in net.node_evals:
            if id(fn) not in act_code:
                raise ValueError(f"genome {genome.key}: activation {fn!r} is not one the batched evaluator runs")
            slot.append(slots[node])
            act.append(act_code[id(fn)])
            bias.append(b)
            resp.append(r)
            for i, weight in links:
                src.append(slots[i])
                w.append(weight)
            link_ptr.append(len(src))
        node_ptr.append(len(slot))
    return CompiledPopulation(np.array(node_ptr, np.int64), np.array(slot, np.int64), np.array(act, np.int64),
                              np.array(bias, np.float64), np.array(resp, np.float64), np.array(link_ptr, np.int64),
                              np.array(src, np.int64), np.array(w, np.float64), n_slots)


@njit(cache=True, inline="always")
def _act(code, z):
    if code == 0:
        z = max(-60.0, min(60.0, 5.0 * z))
        return 1.0 / (1.0 + math.exp(-z))
    if code == 1:
        z = max(-60.0, min(60.0, 2.5 * z))
        return math.tanh(z)
    if code == 2:
        return z if z > 0.0 else 0.0
    if code == 3:
        return z
    if code == 4:
        return max(-1.0, min(1.0, z))
    if code == 5:
        z = max(-60.0, min(60.0, 5.0 * z))
        return math.sin(z)
    if code == 6:
        z = max(-3.4, min(3.4, z))
        return math.exp(-5.0 * z ** 2)
    if code == 7:
        return z if z > 0.0 else math.exp(z) - 1
    if code == 8:
        return z if z > 0.0 else 0.005 * z
    if code == 9:
        lam = 1.0507009873554804934193349852946
        alpha = 1.6732632423543772848170429916717
        return lam * z if z > 0.0 else lam * alpha * (math.exp(z) - 1)
    z = max(-60.0, min(60.0, 5.0 * z))
    return 0.2 * math.log(1 + math.exp(z))


@parallel_kernel
def _activate(out, scratch, inputs, car_genome, node_ptr, node_slot, node_act, node_bias, node_resp,
              link_ptr, link_src, link_w):
    for c in prange(inputs.shape[0]):
        vals = scratch[c]
        vals[:] = 0.0
        for i in range(inputs.shape[1]):
            vals[i] = inputs[c, i]
        g = car_genome[c]
        for k in range(node_ptr[g], node_ptr[g + 1]):
            s = 0.0
            for j in range(link_ptr[k], link_ptr[k + 1]):
                s += vals[link_src[j]] * link_w[j]
            vals[node_slot[k]] = _act(node_act[k], node_bias[k] + node_resp[k] * s)
        for o in range(out.shape[1]):
            out[c, o] = vals[inputs.shape[1] + o]


def activate(net: CompiledPopulation, inputs: np.ndarray, car_genome: np.ndarray) -> np.ndarray:
    """Outputs (N, 4) for N cars, car i driven by genome car_genome[i]; inputs (N, 15)."""
    n = len(inputs)
    out = np.empty((n, N_OUT))
    scratch = np.empty((n, net.n_slots))
    from ..sim import apply_threads

    apply_threads()
    _activate(out, scratch, np.ascontiguousarray(inputs, dtype=np.float64), np.asarray(car_genome, np.int64),
              net.node_ptr, net.node_slot, net.node_act, net.node_bias, net.node_resp, net.link_ptr, net.link_src,
              net.link_w)
    return out


RAY_SCALE = 5.0  # rays in units of 10 m: in an 8 m corridor the side rays differ by tenths, not hundredths


def neat_inputs(obs: dict, wheelbase: float = 2.6, lr: float = 1.3) -> np.ndarray:
    """The NEAT driving paper's 15 inputs from the env's rays + proprio: the 12 rays (distance / 10 m for
    the default 50 m range), forward and lateral speed of the car's centre / 10 m/s,
    longitudinal acceleration / 4 m/s^2."""
    p = np.asarray(obs["proprio"], np.float64)
    speed, steer, accel = p[:, 0], p[:, 1], p[:, 3]
    beta = np.arctan(lr / wheelbase * np.tan(steer))  # slip angle at the centre (the bicycle model)
    return np.concatenate([RAY_SCALE * np.asarray(obs["rays"], np.float64), (speed * np.cos(beta))[:, None] / 10.0,
                           (speed * np.sin(beta))[:, None] / 10.0, accel[:, None] / 4.0], axis=1)


class NEATDriver:
    """One compiled NEAT network (or a population, one genome per car) as a driver."""

    uses_privileged = False
    obs_mode = ["rays", "proprio"]
    action_mode = "neat"

    def __init__(self, net: CompiledPopulation, car_genome: np.ndarray | None = None, genome_key: int | None = None):
        self.net = net
        self.car_genome = car_genome
        self.genome_key = genome_key

    def reset(self, n: int) -> None:
        pass

    def act(self, obs, state=None) -> np.ndarray:
        x = neat_inputs(obs)
        genomes = self.car_genome if self.car_genome is not None else np.zeros(len(x), np.int64)
        return activate(self.net, x, genomes).astype(np.float32)

    def config(self) -> dict:
        return {"n_slots": self.net.n_slots, "genome_key": self.genome_key, "obs_mode": self.obs_mode,
                "action_mode": self.action_mode, "inputs": "rays 12 / 10 m, forward and lateral speed / 10 m/s, accel / 4 m/s^2"}

    def state(self) -> dict:
        import torch

        return {k: torch.from_numpy(v.copy()) for k, v in self.net.to_state().items()}

    @classmethod
    def from_file(cls, config: dict, state: dict, device: str = "cpu") -> "NEATDriver":
        arrays = {k: v.numpy() for k, v in state.items()}
        net = CompiledPopulation(**arrays, n_slots=int(config["n_slots"]))
        return cls(net, genome_key=config.get("genome_key"))
