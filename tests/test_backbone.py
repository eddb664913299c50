"""The frozen ResNet-50 of seed 002: torchvision-layout weights in, nothing of it trained."""

import pytest
import torch

from drivelab.models import build_model
from drivelab.models.resnet50 import FrozenResNet, ResNet50Backbone


def _torchvision_like_file(path, prefix=""):
    """A state dict in torchvision's ResNet-50 layout (its keys, an fc of 1000 classes)."""
    torch.manual_seed(1)
    state = ResNet50Backbone().state_dict()
    state = {prefix + k: torch.randn_like(v) if v.is_floating_point() else v for k, v in state.items()}
    state[prefix + "fc.weight"] = torch.zeros(1000, 2048)
    state[prefix + "fc.bias"] = torch.zeros(1000)
    torch.save(state, path)
    return state


@pytest.mark.parametrize("prefix", ["", "module."])
def test_backbone_weights_load_from_a_torchvision_layout_file(tmp_path, prefix):
    f = tmp_path / "resnet50.pth"
    state = _torchvision_like_file(f, prefix)
    model = build_model({"name": "resnet50_frozen", "input_shape": [66, 200], "outputs": 2,
                         "backbone_weights": str(f)})
    assert torch.equal(model.backbone.layer3[2].conv2.weight, state[prefix + "layer3.2.conv2.weight"])
    assert not any(p.requires_grad for p in model.backbone.parameters())
    assert all(p.requires_grad for p in model.head.parameters())
    model.train()
    assert not model.backbone.training  # BatchNorm statistics stay frozen too
    before = model.backbone.bn1.running_mean.clone()
    out = model(torch.rand(3, 3, 66, 200) * 2 - 1)
    assert out.shape == (3, 2) and torch.equal(model.backbone.bn1.running_mean, before)


def test_bad_backbone_files_are_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="no such file"):
        FrozenResNet(backbone_weights=str(tmp_path / "missing.pth"))
    junk = tmp_path / "junk.pth"
    junk.write_bytes(b"not a torch file")
    with pytest.raises(ValueError, match="junk.pth: not a readable torch state dict"):
        FrozenResNet(backbone_weights=str(junk))
    small = tmp_path / "resnet18.pth"
    torch.save({"conv1.weight": torch.zeros(64, 3, 7, 7)}, small)
    with pytest.raises(ValueError, match="resnet18.pth: not a ResNet-50 state dict"):
        FrozenResNet(backbone_weights=str(small))
    state = ResNet50Backbone().state_dict()
    state["layer1.0.conv1.weight"] = torch.zeros(1, 1, 1, 1)
    wrong = tmp_path / "wrong.pth"
    torch.save(state, wrong)
    with pytest.raises(ValueError, match=r"layer1.0.conv1.weight has shape \(1, 1, 1, 1\)"):
        FrozenResNet(backbone_weights=str(wrong))


def test_pretrained_backbone_file_loads_as_backbone_weights(tmp_path):
    from drivelab.learn.pretrain import pretrain_backbone

    f = tmp_path / "backbone.pth"
    summary = pretrain_backbone(f, minutes=0.005, batch_size=4, seed=0, log=lambda *_: None)
    assert summary["steps"] >= 1 and f.is_file()
    model = FrozenResNet(backbone_weights=str(f))
    saved = torch.load(f, weights_only=True)
    assert torch.equal(model.backbone.conv1.weight, saved["conv1.weight"]) and saved["fc.weight"].shape == (5, 2048)
