"""NVIDIA PilotNet (Bojarski et al. 2016) and the RC-car thesis's branched CNN+MLP.

PilotNet: 66x200x3 in (normalised to [-1, 1] by the dataset/driver), convs 24, 36, 48
(5x5 / 2) and 64, 64 (3x3 / 1); the paper does not name the activation, ReLU here as in
most reimplementations. Flattened conv output 64 x 1 x 18 = 1,152, then FC 100,
50, 10 and ``outputs`` (1: steering; 2: steering and throttle, the RC-car thesis). About 250 k
parameters. ``channels = 3 n`` takes n memory frames (the RC-car thesis's §3.4).

CNN+MLP (the RC-car thesis's §3.2.2): the PilotNet convolutions on the image, an MLP on the
previous car state (steering, throttle), their features concatenated into FC layers,
dropout 0.3 after every FC layer.
"""

from __future__ import annotations

import torch
from torch import nn


def pilotnet_convs(channels: int = 3) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(channels, 24, 5, stride=2), nn.ReLU(),
        nn.Conv2d(24, 36, 5, stride=2), nn.ReLU(),
        nn.Conv2d(36, 48, 5, stride=2), nn.ReLU(),
        nn.Conv2d(48, 64, 3), nn.ReLU(),
        nn.Conv2d(64, 64, 3), nn.ReLU(),
        nn.Flatten(),
    )


def _flat_size(convs: nn.Module, channels: int, shape) -> int:
    with torch.no_grad():
        try:
            return int(convs(torch.zeros(1, channels, *shape)).shape[1])
        except RuntimeError:  # torch's "kernel size can't be greater than actual input size"
            raise ValueError(f"input_shape {list(shape)} is too small for PilotNet's five unpadded convolutions "
                             "(at least 61 x 61; its own input is 66 x 200)") from None


class PilotNet(nn.Module):
    def __init__(self, input_shape=(66, 200), channels: int = 3, outputs: int = 1, dropout: float = 0.0):
        super().__init__()
        self.features = pilotnet_convs(channels)
        flat = _flat_size(self.features, channels, input_shape)
        layers: list[nn.Module] = []
        for a, b in ((flat, 100), (100, 50), (50, 10)):
            layers += [nn.Linear(a, b), nn.ReLU()] + ([nn.Dropout(dropout)] if dropout else [])
        self.head = nn.Sequential(*layers, nn.Linear(10, outputs))

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(image))


class CNNMLP(nn.Module):
    """The RC-car thesis's branched model: image -> PilotNet convs, state -> MLP, joined by FCs."""

    def __init__(self, input_shape=(66, 200), channels: int = 3, state_size: int = 2, outputs: int = 2,
                 dropout: float = 0.3):
        super().__init__()
        self.features = pilotnet_convs(channels)
        flat = _flat_size(self.features, channels, input_shape)
        self.image_fc = nn.Sequential(nn.Linear(flat, 100), nn.ReLU(), nn.Dropout(dropout))
        self.state_mlp = nn.Sequential(nn.Linear(state_size, 16), nn.ReLU(), nn.Dropout(dropout),
                                       nn.Linear(16, 16), nn.ReLU(), nn.Dropout(dropout))
        self.head = nn.Sequential(nn.Linear(116, 50), nn.ReLU(), nn.Dropout(dropout),
                                  nn.Linear(50, 10), nn.ReLU(), nn.Dropout(dropout), nn.Linear(10, outputs))

    def forward(self, image: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        return self.head(torch.cat([self.image_fc(self.features(image)), self.state_mlp(state)], dim=1))
