"""The RC-car thesis's §3.2.3: a frozen ResNet-50 backbone with a trainable fully connected head.

The backbone is ResNet-50 (He et al. 2016: bottleneck blocks 3, 4, 6, 3) with
torchvision's parameter names, so ``backbone_weights`` can be a torchvision ResNet-50
state dict (``torch.save(torchvision.models.resnet50(weights=...).state_dict(), F)``);
its ``fc.*`` entries are ignored. The RC-car thesis used ImageNet weights; where they cannot be
fetched, :func:`drivelab.learn.pretrain.pretrain_backbone` trains one here on another
task. Frozen means no gradients and BatchNorm kept in eval mode. Inputs in [-1, 1] (the
driver's preprocessing) are mapped to ImageNet's normalisation first.
"""

from __future__ import annotations

from pathlib import Path

import torch
from torch import nn

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


class Bottleneck(nn.Module):
    expansion = 4

    def __init__(self, cin: int, width: int, stride: int = 1):
        super().__init__()
        cout = width * self.expansion
        self.conv1 = nn.Conv2d(cin, width, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(width)
        self.conv2 = nn.Conv2d(width, width, 3, stride=stride, padding=1, bias=False)
        self.bn2 = nn.BatchNorm2d(width)
        self.conv3 = nn.Conv2d(width, cout, 1, bias=False)
        self.bn3 = nn.BatchNorm2d(cout)
        self.relu = nn.ReLU(inplace=True)
        self.downsample = None
        if stride != 1 or cin != cout:
            self.downsample = nn.Sequential(nn.Conv2d(cin, cout, 1, stride=stride, bias=False), nn.BatchNorm2d(cout))

    def forward(self, x):
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.relu(self.bn2(self.conv2(out)))
        out = self.bn3(self.conv3(out))
        return self.relu(out + (x if self.downsample is None else self.downsample(x)))


class ResNet50Backbone(nn.Module):
    """ResNet-50 up to global average pooling: (N, 3, H, W) -> (N, 2048)."""

    def __init__(self):
        super().__init__()
        self.conv1 = nn.Conv2d(3, 64, 7, stride=2, padding=3, bias=False)
        self.bn1 = nn.BatchNorm2d(64)
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(3, stride=2, padding=1)
        cin, layers = 64, []
        for width, blocks, stride in ((64, 3, 1), (128, 4, 2), (256, 6, 2), (512, 3, 2)):
            stage = []
            for b in range(blocks):
                stage.append(Bottleneck(cin, width, stride if b == 0 else 1))
                cin = width * Bottleneck.expansion
            layers.append(nn.Sequential(*stage))
        self.layer1, self.layer2, self.layer3, self.layer4 = layers
        self.avgpool = nn.AdaptiveAvgPool2d(1)

    def forward(self, x):
        x = self.maxpool(self.relu(self.bn1(self.conv1(x))))
        x = self.layer4(self.layer3(self.layer2(self.layer1(x))))
        return torch.flatten(self.avgpool(x), 1)


def load_backbone_weights(backbone: ResNet50Backbone, path: str | Path) -> None:
    """Load a torchvision-style ResNet-50 state dict (``fc.*`` ignored); errors name the file."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"backbone weights {path}: no such file")
    try:
        state = torch.load(path, weights_only=True, map_location="cpu")
    except Exception as exc:  # noqa: BLE001 - any unpickling failure is an unreadable file
        raise ValueError(f"backbone weights {path}: not a readable torch state dict ({type(exc).__name__})") from None
    if isinstance(state, dict) and "state_dict" in state and isinstance(state["state_dict"], dict):
        state = state["state_dict"]
    if not isinstance(state, dict):
        raise ValueError(f"backbone weights {path}: expected a state dict, got {type(state).__name__}")
    state = {k.removeprefix("module."): v for k, v in state.items() if not k.removeprefix("module.").startswith("fc.")}
    own = backbone.state_dict()
    missing = sorted(set(own) - set(state))
    unexpected = sorted(set(state) - set(own))
    if missing or unexpected:
        raise ValueError(f"backbone weights {path}: not a ResNet-50 state dict (missing {missing[:3]}, "
                         f"unexpected {unexpected[:3]}{'...' if len(missing) + len(unexpected) > 6 else ''})")
    bad = [k for k in own if tuple(own[k].shape) != tuple(state[k].shape)]
    if bad:
        raise ValueError(f"backbone weights {path}: {bad[0]} has shape {tuple(state[bad[0]].shape)}, "
                         f"ResNet-50 needs {tuple(own[bad[0]].shape)}")
    backbone.load_state_dict(state)


class FrozenResNet(nn.Module):
    """Frozen ResNet-50 features -> FC 256 -> FC 64 -> ``outputs`` (steering[, throttle])."""

    def __init__(self, input_shape=(66, 200), channels: int = 3, outputs: int = 1, dropout: float = 0.2,
                 backbone_weights: str | None = None):
        super().__init__()
        if channels != 3:
            raise ValueError(f"the frozen ResNet takes one RGB frame (channels 3), got {channels}")
        self.backbone = ResNet50Backbone()
        if backbone_weights:
            load_backbone_weights(self.backbone, backbone_weights)
        for p in self.backbone.parameters():
            p.requires_grad_(False)
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1))
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1))
        self.head = nn.Sequential(nn.Linear(2048, 256), nn.ReLU(), nn.Dropout(dropout),
                                  nn.Linear(256, 64), nn.ReLU(), nn.Dropout(dropout), nn.Linear(64, outputs))

    def train(self, mode: bool = True):
        super().train(mode)
        self.backbone.eval()  # frozen: BatchNorm keeps its statistics
        return self

    def features(self, image: torch.Tensor) -> torch.Tensor:
        with torch.no_grad():
            return self.backbone(((image + 1.0) * 0.5 - self.mean) / self.std)

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(image))
