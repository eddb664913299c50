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

``vbn``: the size of a reference batch for virtual batch normalization (Salimans et al.
2016 and 2017; 0, the default, is the network without it). Each convolution and the dense
512 layer is followed by a normalisation whose per-channel mean and variance are those of
the reference frames passed through the network's own weights (each layer normalised in
turn, as batch norm does in training), with a learnable scale and shift. The statistics
depend only on the weights, so they are computed once per network, not per frame (and a
population folds them into the layers before, :meth:`AtariCNN.fold`, so a step costs what it
costs without VBN): a fixed
batch makes the policy's output a deterministic function of its input (batch norm on the
live frames would not be), and standardising the activations across typical frames makes
the action depend on what the camera sees. The reference frames are a buffer
(``reference``, uint8 (vbn, C, H, W), the model's input times 255) set with
:meth:`AtariCNN.set_reference`; the statistics are buffers too, so a saved network keeps
both.
"""

from __future__ import annotations

from typing import Literal

import torch
from torch import nn


def conv_out(size: int, kernel: int, stride: int) -> int:
    return (size - kernel) // stride + 1


class VirtualBatchNorm(nn.Module):
    """Batch norm with fixed statistics (``mean``, ``var``: measured on the reference batch)."""

    def __init__(self, channels: int, eps: float = 1e-5):
        super().__init__()
        self.eps = eps
        self.weight = nn.Parameter(torch.ones(channels))
        self.bias = nn.Parameter(torch.zeros(channels))
        self.register_buffer("mean", torch.zeros(channels))
        self.register_buffer("var", torch.ones(channels))

    def forward(self, x: torch.Tensor, mean: torch.Tensor | None = None, var: torch.Tensor | None = None):
        shape = (1, -1) + (1,) * (x.dim() - 2)
        mean = self.mean if mean is None else mean
        var = self.var if var is None else var
        scale = self.weight * torch.rsqrt(var + self.eps)
        return x * scale.reshape(shape) + (self.bias - mean * scale).reshape(shape)

    @staticmethod
    def moments(x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Per-channel mean and (biased) variance of a batch, as batch norm measures them."""
        dims = [0] + list(range(2, x.dim()))
        return x.mean(dims), x.var(dims, unbiased=False)


class AtariCNN(nn.Module):
    def __init__(self, input_shape=(80, 80), channels: int = 3, outputs: int = 15,
                 init: Literal["torch", "keras"] = "torch", vbn: int = 0):
        super().__init__()
        h, w = int(input_shape[0]), int(input_shape[1])
        for k, s in ((8, 4), (4, 2), (3, 1)):
            h, w = conv_out(h, k, s), conv_out(w, k, s)
        if min(h, w) < 1:
            raise ValueError(f"AtariCNN: input {tuple(input_shape)} is too small for its three convolutions")
        if isinstance(vbn, bool) or not isinstance(vbn, int) or vbn < 0 or vbn == 1:
            raise ValueError(f"AtariCNN: vbn {vbn!r}: expected 0 (off) or a reference batch size of at least 2")
        self.vbn = vbn

        def norm(n):  # nothing when VBN is off, so the network and its parameters are as before
            return [VirtualBatchNorm(n)] if vbn else []

        self.features = nn.Sequential(
            nn.Conv2d(channels, 32, 8, stride=4), *norm(32), nn.ReLU(),
            nn.Conv2d(32, 64, 4, stride=2), *norm(64), nn.ReLU(),
            nn.Conv2d(64, 64, 3, stride=1), *norm(64), nn.ReLU(),
            nn.Flatten(),
        )
        self.head = nn.Sequential(nn.Linear(64 * h * w, 512), *norm(512), nn.ReLU(), nn.Linear(512, outputs))
        if vbn:
            self.register_buffer("reference", torch.zeros(vbn, channels, int(input_shape[0]), int(input_shape[1]),
                                                          dtype=torch.uint8))
        if init == "keras":
            for layer in self.modules():
                if isinstance(layer, (nn.Conv2d, nn.Linear)):
                    nn.init.xavier_uniform_(layer.weight)
                    nn.init.zeros_(layer.bias)
        elif init != "torch":
            raise ValueError(f"AtariCNN: init {init!r}: expected torch or keras")

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(image))

    # -- virtual batch normalization ----------------------------------------------------
    def reference_statistics(self) -> dict[str, torch.Tensor]:
        """The VBN statistics of the current weights: the reference frames through the
        network, each normalisation layer measuring its input and normalising with it.
        Keyed by buffer name (``features.1.mean``...), so they can stand in for the buffers."""
        x = self.reference.float().div(255.0)  # as frames_to_tensor makes a camera frame
        stats = {}
        for prefix, block in (("features", self.features), ("head", self.head)):
            for i, layer in enumerate(block):
                if isinstance(layer, VirtualBatchNorm):
                    mean, var = layer.moments(x)
                    stats[f"{prefix}.{i}.mean"], stats[f"{prefix}.{i}.var"] = mean, var
                    x = layer(x, mean, var)
                elif isinstance(layer, nn.Linear) and layer is self.head[-1]:
                    break  # the output layer needs no statistics
                else:
                    x = layer(x)
        return stats

    def fold(self, params: dict[str, torch.Tensor], stats: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """The parameters of this network without VBN (``vbn=0``) that compute what it computes
        with ``stats`` fixed: each normalisation folded into the layer before it. Tensors may
        carry leading batch dimensions (a population's individuals)."""
        out, prefix_index = {}, None
        for prefix, block in (("features", self.features), ("head", self.head)):
            plain = 0  # the layer's index in the network without VBN
            for i, layer in enumerate(block):
                if isinstance(layer, VirtualBatchNorm):
                    name = f"{prefix}.{i}"
                    scale = params[f"{name}.weight"] * torch.rsqrt(stats[f"{name}.var"] + layer.eps)
                    weight, bias = out[f"{prefix_index}.weight"], out[f"{prefix_index}.bias"]
                    out[f"{prefix_index}.weight"] = weight * scale.reshape(scale.shape + (1,) * (weight.dim() - scale.dim()))
                    out[f"{prefix_index}.bias"] = (bias - stats[f"{name}.mean"]) * scale + params[f"{name}.bias"]
                    continue
                if isinstance(layer, (nn.Conv2d, nn.Linear)):
                    prefix_index = f"{prefix}.{plain}"
                    out[f"{prefix_index}.weight"] = params[f"{prefix}.{i}.weight"]
                    out[f"{prefix_index}.bias"] = params[f"{prefix}.{i}.bias"]
                plain += 1
        return out

    @torch.no_grad()
    def refresh_statistics(self) -> None:
        """Measure the VBN statistics again (after the weights or the reference changed)."""
        buffers = dict(self.named_buffers())
        for name, value in self.reference_statistics().items():
            buffers[name].copy_(value)

    @torch.no_grad()
    def set_reference(self, frames) -> None:
        """Store the reference batch (uint8 (vbn, C, H, W)) and measure its statistics."""
        if not self.vbn:
            raise ValueError("AtariCNN: set_reference needs a model built with vbn > 0")
        frames = torch.as_tensor(frames)
        if frames.dtype != torch.uint8 or tuple(frames.shape) != tuple(self.reference.shape):
            raise ValueError(f"AtariCNN: reference frames {tuple(frames.shape)} {frames.dtype}: expected uint8 "
                             f"{tuple(self.reference.shape)}")
        self.reference.copy_(frames.to(self.reference.device))
        self.refresh_statistics()
