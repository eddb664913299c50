"""torch nn.Modules behind drivers, by name (config-driven, so a driver file rebuilds them)."""

from __future__ import annotations

import torch
from torch import nn


class MLP(nn.Module):
    """A plain multilayer perceptron: tanh hidden layers, linear output."""

    def __init__(self, sizes: list[int]):
        super().__init__()
        if len(sizes) < 2:
            raise ValueError(f"MLP sizes need an input and an output, got {sizes}")
        layers: list[nn.Module] = []
        for a, b in zip(sizes[:-1], sizes[1:]):
            layers += [nn.Linear(a, b), nn.Tanh()]
        self.net = nn.Sequential(*layers[:-1])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


MODELS = {"mlp": MLP}


def build_model(spec: dict) -> nn.Module:
    """``{"name": "mlp", "sizes": [18, 64, 2]}`` -> the module."""
    name = spec.get("name")
    if name not in MODELS:
        raise ValueError(f"unknown model {name!r}; known models: {', '.join(MODELS)}")
    kwargs = {k: v for k, v in spec.items() if k != "name"}
    try:
        return MODELS[name](**kwargs)
    except TypeError as exc:
        raise ValueError(f"model {name!r}: bad arguments {kwargs}: {exc}") from None
