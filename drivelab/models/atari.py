"""The neuroevolution study's CNN: the DQN "Atari" network Felix Yu's DDQN used on the Donkey sim.

conv 32 8x8/4, conv 64 4x4/2, conv 64 3x3/1 (ReLU), dense 512 (ReLU), dense
``outputs`` linear. On 80x80x3 RGB that is 1.26 M parameters. Input: (N, C, H, W)
floats in [0, 1].

``init``: ``torch`` (PyTorch's defaults) or ``keras`` (Glorot-uniform weights, zero biases:
Keras's defaults, so the network as Felix Yu's and the neuroevolution study's code built it). It matters to
neuroevolution, which starts from the initialisation: with PyTorch's random biases the
logits hardly depend on the image (on 400 road frames a random network picks one action
for 99.8 % of them, against about 90 % with Keras's), so such a network steers the same
whatever it sees.
"""

from __future__ import annotations

from typing import Literal

import torch
from torch import nn


def conv_out(size: int, kernel: int, stride: int) -> int:
    return (size - kernel) // stride + 1


class AtariCNN(nn.Module):
    def __init__(self, input_shape=(80, 80), channels: int = 3, outputs: int = 15,
                 init: Literal["torch", "keras"] = "torch"):
        super().__init__()
        h, w = int(input_shape[0]), int(input_shape[1])
        for k, s in ((8, 4), (4, 2), (3, 1)):
            h, w = conv_out(h, k, s), conv_out(w, k, s)
        if min(h, w) < 1:
            raise ValueError(f"AtariCNN: input {tuple(input_shape)} is too small for its three convolutions")
        self.features = nn.Sequential(
            nn.Conv2d(channels, 32, 8, stride=4), nn.ReLU(),
            nn.Conv2d(32, 64, 4, stride=2), nn.ReLU(),
            nn.Conv2d(64, 64, 3, stride=1), nn.ReLU(),
            nn.Flatten(),
        )
        self.head = nn.Sequential(nn.Linear(64 * h * w, 512), nn.ReLU(), nn.Linear(512, outputs))
        if init == "keras":
            for layer in self.modules():
                if isinstance(layer, (nn.Conv2d, nn.Linear)):
                    nn.init.xavier_uniform_(layer.weight)
                    nn.init.zeros_(layer.bias)
        elif init != "torch":
            raise ValueError(f"AtariCNN: init {init!r}: expected torch or keras")

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(image))
