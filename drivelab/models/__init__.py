"""torch nn.Modules behind drivers, by name (config-driven, so a driver file rebuilds them).

Input convention: a model that sees the camera takes ``(N, C, H, W)`` floats first; a
model that sees vector observations takes ``(N, F)`` floats (after the image, if both).
"""

from __future__ import annotations

import torch
from torch import nn

from .agbc import GenomeCNN
from .atari import AtariCNN
from .classic import VGG, DenseNetBC, ResNet
from .mlp import MLP
from .pilotnet import CNNMLP, PilotNet
from .resnet50 import FrozenResNet

MODELS = {"mlp": MLP, "atari_cnn": AtariCNN, "pilotnet": PilotNet, "cnn_mlp": CNNMLP, "resnet": ResNet,
          "vgg": VGG, "densenet_bc": DenseNetBC, "resnet50_frozen": FrozenResNet, "agbc": GenomeCNN}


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


DEVICES = ("auto", "cpu", "cuda")


def resolve_device(name: str | torch.device | None = "auto") -> torch.device:
    """``auto``: CUDA when torch sees it, else the CPU; ``cuda`` without CUDA is an error."""
    if isinstance(name, torch.device):
        return name
    name = name or "auto"
    if name not in DEVICES and not str(name).startswith("cuda:"):
        raise ValueError(f"device {name!r}: expected one of {', '.join(DEVICES)}")
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if str(name).startswith("cuda") and not torch.cuda.is_available():
        raise ValueError(f"device {name!r}: torch sees no CUDA device here (use --device cpu or auto)")
    return torch.device(name)


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


def count_macs(model: nn.Module, *inputs: torch.Tensor) -> int:
    """Multiply-accumulates of one forward pass per sample, counted on its convolutions and
    linear layers while ``model`` runs on ``inputs`` (e.g. ``torch.zeros(1, 3, 66, 200)``)."""
    counts: list[int] = []

    def count(module, _inputs, out):
        per_output = module.in_features if isinstance(module, nn.Linear) else (
            module.in_channels // module.groups * module.kernel_size[0] * module.kernel_size[1])
        counts.append(out[0].numel() * per_output)

    hooks = [m.register_forward_hook(count) for m in model.modules() if isinstance(m, (nn.Conv2d, nn.Linear))]
    was_training = model.training
    try:
        with torch.no_grad():
            model.eval()(*inputs)
    finally:
        model.train(was_training)
        for h in hooks:
            h.remove()
    return sum(counts)


__all__ = ["GenomeCNN", "MLP", "AtariCNN", "PilotNet", "CNNMLP", "ResNet", "FrozenResNet", "VGG", "DenseNetBC", "MODELS", "build_model", "count_parameters", "count_macs",
           "resolve_device", "DEVICES"]
