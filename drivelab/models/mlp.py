"""A plain multilayer perceptron for vector observations (rays, proprio, state)."""

from __future__ import annotations

import torch
from torch import nn


class MLP(nn.Module):
    """tanh hidden layers, linear output. ``sizes = [inputs, hidden..., outputs]``.

    ``norm = [means, stds]`` (one per input) standardises the inputs first: fixed
    buffers, not parameters (neuroevolution measures them once, as Salimans et al.).
    """

    def __init__(self, sizes: list[int], norm: list[list[float]] | None = None):
        super().__init__()
        if len(sizes) < 2:
            raise ValueError(f"MLP sizes need an input and an output, got {sizes}")
        mean, std = (norm if norm is not None else ([0.0] * sizes[0], [1.0] * sizes[0]))
        if len(mean) != sizes[0] or len(std) != sizes[0]:
            raise ValueError(f"MLP norm needs {sizes[0]} means and stds, got {len(mean)} and {len(std)}")
        self.register_buffer("in_mean", torch.tensor(mean, dtype=torch.float32))
        self.register_buffer("in_scale", 1.0 / torch.tensor(std, dtype=torch.float32).clamp_min(1e-6))
        layers: list[nn.Module] = []
        for a, b in zip(sizes[:-1], sizes[1:]):
            layers += [nn.Linear(a, b), nn.Tanh()]
        self.net = nn.Sequential(*layers[:-1])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net((x - self.in_mean) * self.in_scale)
