"""AGBC's search space (the AGBC paper's §3, after CNN-GA): a CNN as a list of units, and its decoding.

A unit is a **skip unit** - two 3x3 convolutions with BatchNorm and ReLU and a shortcut
(a 1x1 convolution where the channels change) - with output channels from
{32, 64, 128, 256, 512}, or a **pool unit** (2x2, max or average). A genome string names
the units in order, the style of the AGBC paper's Fig. 9: ``S64-S128-Pmax-S256-Pavg``.

Invariants (:func:`check`): at least one skip unit; the first skip unit takes the image's
channels and every other one the previous skip unit's output (the channel chain, which
the string makes implicit); no more pool units than halvings the input allows
(``floor(log2(min(H, W)))``: 6 for 66x200). Decoding gives every unit its own weights
(CNN-GA's reference code shares the weights of same-named units, a known bug), then
global average pooling and one linear layer, so any input size works.
"""

from __future__ import annotations

import math
import re

from torch import nn
import torch.nn.functional as F

CHANNELS = (32, 64, 128, 256, 512)
UNIT = re.compile(r"^(S(32|64|128|256|512)|P(max|avg))$")


def parse(genome: str) -> list[str]:
    units = [u for u in str(genome).split("-") if u]
    for u in units:
        if not UNIT.match(u):
            raise ValueError(f"genome {genome!r}: unit {u!r} is not S<channels> (channels in {CHANNELS}) "
                             "or Pmax / Pavg")
    return units


def max_pools(input_shape) -> int:
    """Pool units an input of this size allows: each halves it, down to at least 1x1."""
    return int(math.floor(math.log2(max(1, min(int(s) for s in input_shape)))))


def check(units: list[str], input_shape) -> None:
    """Raise ValueError unless the genome keeps the invariants."""
    for u in units:
        if not UNIT.match(u):
            raise ValueError(f"unit {u!r} is not S<channels> or Pmax / Pavg")
    if not any(u.startswith("S") for u in units):
        raise ValueError(f"genome {'-'.join(units)!r} has no skip unit")
    pools = sum(u.startswith("P") for u in units)
    if pools > max_pools(input_shape):
        raise ValueError(f"genome {'-'.join(units)!r} has {pools} pool units; a "
                         f"{'x'.join(map(str, input_shape))} input allows {max_pools(input_shape)}")


def channel_chain(units: list[str], channels: int = 3) -> list[tuple[int, int]]:
    """(in, out) channels of each skip unit, in order."""
    chain, c = [], channels
    for u in units:
        if u.startswith("S"):
            out = int(u[1:])
            chain.append((c, out))
            c = out
    return chain


def macs(units: list[str], input_shape, channels: int = 3, outputs: int = 1) -> int:
    """Multiply-accumulates per image of the decoded network: its convolutions and its head
    (BatchNorm, ReLU and pooling cost little beside them)."""
    h, w = (int(s) for s in input_shape)
    total, c = 0, channels
    for u in units:
        if u.startswith("S"):
            out = int(u[1:])
            total += h * w * (9 * c * out + 9 * out * out + (c * out if c != out else 0))
            c = out
        else:  # a 2x2 pool floors odd sizes, as nn.MaxPool2d(2) does
            h, w = h // 2, w // 2
    return total + c * outputs


class SkipUnit(nn.Module):
    def __init__(self, cin: int, cout: int):
        super().__init__()
        self.conv1 = nn.Conv2d(cin, cout, 3, 1, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(cout)
        self.conv2 = nn.Conv2d(cout, cout, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(cout)
        self.shortcut = nn.Sequential() if cin == cout else nn.Sequential(nn.Conv2d(cin, cout, 1, bias=False),
                                                                          nn.BatchNorm2d(cout))

    def forward(self, x):
        out = F.relu(self.bn1(self.conv1(x)))
        return F.relu(self.bn2(self.conv2(out)) + self.shortcut(x))


class GenomeCNN(nn.Module):
    """The network a genome string describes (steering regression, or ``outputs`` values)."""

    def __init__(self, genome: str, input_shape=(66, 200), channels: int = 3, outputs: int = 1):
        super().__init__()
        units = parse(genome)
        check(units, input_shape)
        self.genome = "-".join(units)
        layers: list[nn.Module] = []
        c = channels
        for u in units:
            if u.startswith("S"):
                layers.append(SkipUnit(c, int(u[1:])))
                c = int(u[1:])
            else:
                layers.append(nn.MaxPool2d(2) if u == "Pmax" else nn.AvgPool2d(2))
        self.features = nn.Sequential(*layers, nn.AdaptiveAvgPool2d(1), nn.Flatten())
        self.head = nn.Linear(c, outputs)

    def forward(self, image):
        return self.head(self.features(image))
