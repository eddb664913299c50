"""Transforms, balancing, the decoded cache, the models, and behavior cloning end to end."""

import json
import os

import numpy as np
import pytest
import torch

from drivelab.data import read_udacity
from drivelab.data import transforms as T
from drivelab.data.balance import drop_before_recovery, flatten, histogram, upsample
from drivelab.data.dataset import DecodedCache, DrivingDataset
from drivelab.data.images import decode
from drivelab.data.record import record
from drivelab.drivers import PurePursuit
from drivelab.drivers.preprocess import Preprocess
from drivelab.drivers.saved import load_driver
from drivelab import learn
from drivelab.learn import RunDir
from drivelab.learn.bc import split_by_drive
from drivelab.models import build_model, count_macs, count_parameters
from tests.conftest import cli

RNG = np.random.default_rng(0)
IMG = RNG.integers(0, 256, size=(66, 200, 3), dtype=np.uint8)


def test_flip_twice_is_the_identity_and_negates_steering():
    once, s1 = T.flip(IMG, 0.3)
    twice, s2 = T.flip(once, s1)
    assert s1 == -0.3 and s2 == 0.3 and np.array_equal(twice, IMG)
    assert np.array_equal(once[:, 0], IMG[:, -1])


def test_shift_moves_the_picture_and_corrects_steering_the_right_way():
    img = np.zeros((10, 50, 3), np.uint8)
    img[:, 20] = 255
    moved, steer = T.shift(img, 0.0, 5, steer_per_px=0.01)
    assert moved[0, 25, 0] == 255 and moved[0, 20, 0] == 0
    assert steer == pytest.approx(0.05)  # road moved right: the car is left of it, steer right
    assert T.shift(img, 0.0, -5, 0.01)[1] == pytest.approx(-0.05)


def test_side_cameras_steer_back_towards_the_centre(tmp_path):
    out = tmp_path / "rec"
    record(PurePursuit("continuous"), out, laps=2, cameras=("left", "center", "right"), camera_shape=(80, 160),
           max_steps=20)
    log = read_udacity(out)
    ds = DrivingDataset(log, Preprocess(shape=(33, 100)), ("center", "left", "right"), side_correction=0.2)
    row = 3
    center, left, right = (ds.label(row, k)[0] for k in range(3))
    assert left == pytest.approx(min(center + 0.2, 1.0)) and right == pytest.approx(max(center - 0.2, -1.0))
    assert T.SIDE_CORRECTION == 0.2


def test_brightness_shadow_and_horizon():
    bright, s = T.brightness(IMG, 0.1, 0.5)
    assert s == 0.1 and (bright <= IMG).all() and bright.mean() < IMG.mean()
    dark, s = T.shadow(IMG, 0.2, np.random.default_rng(1))
    assert s == 0.2 and (dark <= IMG).all() and (dark < IMG).any()
    moved, s = T.horizon_shift(IMG, -0.4, dy=6)
    assert s == -0.4 and np.array_equal(moved[-1], IMG[-1]) and not np.array_equal(moved, IMG)


def test_crop_resize_normalize():
    frame = RNG.integers(0, 256, size=(160, 320, 3), dtype=np.uint8)
    assert T.crop(frame).shape == (65, 320, 3) and np.array_equal(T.crop(frame)[0], frame[70])
    assert T.crop_rows(80) == (35, 68)  # the 70/25 crop scaled to an 80-row frame
    assert T.resize(T.crop(frame)).shape == (66, 200, 3)
    x = T.normalize(np.array([0, 255], np.uint8))
    assert x.tolist() == [-1.0, 1.0]
    with pytest.raises(ValueError, match="leaves nothing"):
        T.crop(frame, 100, 70)


def test_augment_is_a_function_of_its_generator():
    aug = T.Augment()
    a = aug(IMG, 0.1, np.random.default_rng([0, 1, 2]))
    b = aug(IMG, 0.1, np.random.default_rng([0, 1, 2]))
    assert np.array_equal(a[0], b[0]) and a[1] == b[1] and -1 <= a[1] <= 1


def test_flattening_caps_crowded_bins_near_the_mean():
    steer = np.concatenate([np.zeros(5000), RNG.uniform(-1, 1, 1000)])
    kept = flatten(steer, np.random.default_rng(0))
    before, _ = histogram(steer)
    after, _ = histogram(steer[kept])
    mean = before[before > 0].mean()
    assert before.max() > 4 * mean and after.max() < 1.5 * mean
    assert after.sum() < before.sum()


def test_upsampling_fills_sparse_bins_to_the_mean_and_drops_nothing():
    steer = np.concatenate([np.zeros(500), np.full(20, 0.5), np.full(5, -0.8)])
    idx = upsample(steer, np.random.default_rng(0))
    assert set(range(len(steer))) <= set(idx.tolist())
    counts = {v: int(np.sum(steer[idx] == v)) for v in (0.0, 0.5, -0.8)}
    target = round(np.mean([500, 20, 5]))
    assert counts == {0.0: 500, 0.5: target, -0.8: target}


def test_recovery_sampling_drops_the_lead_in_only():
    rec = np.array([0, 0, 0, 0, 1, 1, 0, 0, 1, 0], bool)
    keep = drop_before_recovery(rec, np.zeros(10, int), frames=2)
    assert keep.tolist() == [0, 1, 4, 5, 8, 9]


def test_split_is_by_drive():
    drives = np.repeat([0, 1, 2, 3, 4], 10)
    tr, va = split_by_drive(drives, 0.2, seed=0)
    assert set(drives[tr]).isdisjoint(drives[va]) and len(va) == 10
    with pytest.raises(ValueError, match="at least 2 drives"):
        split_by_drive(np.zeros(5, int), 0.2, 0)


@pytest.fixture(scope="module")
def small_recording(tmp_path_factory):
    out = tmp_path_factory.mktemp("bc") / "rec"
    record(PurePursuit("continuous"), out, style="circuit", laps=2, cameras=("left", "center", "right"),
           camera_shape=(80, 160), max_steps=60, seed=1)
    return out


def test_decoded_cache_serves_what_decoding_gives_and_is_reused(small_recording, tmp_path):
    log = read_udacity(small_recording)
    pre = Preprocess(shape=(66, 200))
    cache = DecodedCache(log, ["center", "left"], pre, tmp_path / "cache")
    assert cache.built and len(cache) == 2 * len(log)
    for p in (log.paths["center"][0], log.paths["left"][-1]):
        assert np.array_equal(cache.get(p), pre(decode(p)))
    again = DecodedCache(log, ["center", "left"], pre, tmp_path / "cache")
    assert not again.built and again.path == cache.path
    os.utime(log.paths["center"][0], ns=(1, 1))  # a changed file: a new cache, never a stale one
    assert DecodedCache(log, ["center", "left"], pre, tmp_path / "cache").path != cache.path


def test_dataset_items_memory_and_targets(small_recording, tmp_path):
    log = read_udacity(small_recording)
    pre = Preprocess(shape=(66, 200))
    ds = DrivingDataset(log, pre, ("center",), cache_dir=tmp_path / "c", memory=(3, 2), targets="steering_throttle")
    (x,), y = ds[10]
    assert x.shape == (9, 66, 200) and y.shape == (2,) and -1.0 <= float(x.min()) and float(x.max()) <= 1.0
    same = np.flatnonzero(log.drives == log.drives[10])  # rows of the drive, in order
    k = int(np.flatnonzero(same == 10)[0])
    expect = np.concatenate([pre(decode(log.paths["center"][r])) for r in same[[k - 4, k - 2, k]]], axis=-1)
    assert np.allclose(x.permute(1, 2, 0).numpy(), expect / 127.5 - 1.0, atol=1e-6)
    (x0,), _ = ds[0]  # the first frame repeats itself where there is no history
    assert torch.equal(x0[:3], x0[6:])


def test_models_have_their_published_shapes():
    pilot = build_model({"name": "pilotnet"})
    assert 240_000 < count_parameters(pilot) < 260_000
    assert pilot.features(torch.zeros(1, 3, 66, 200)).shape == (1, 1152)
    # five convolutions (24@31x98 5x5x3, 36@14x47 5x5x24, 48@5x22 5x5x36, 64@3x20 3x3x48, 64@1x18 3x3x64)
    # and the dense 1152-100-50-10-1 head, per image; counting leaves the model in training mode
    convs = 24 * 31 * 98 * 75 + 36 * 14 * 47 * 600 + 48 * 5 * 22 * 900 + 64 * 3 * 20 * 432 + 64 * 18 * 576
    assert count_macs(pilot.train(), torch.zeros(2, 3, 66, 200)) == convs + 1152 * 100 + 100 * 50 + 50 * 10 + 10
    assert pilot.training
    x = torch.zeros(2, 3, 66, 200)
    for spec in ({"name": "resnet", "depth": 20}, {"name": "vgg", "depth": 11}, {"name": "vgg", "depth": 16},
                 {"name": "densenet_bc", "depth": 40, "growth": 12}, {"name": "pilotnet", "outputs": 2}):
        assert build_model(spec)(x).shape[0] == 2
    assert build_model({"name": "cnn_mlp"})(x, torch.zeros(2, 2)).shape == (2, 2)
    assert build_model({"name": "pilotnet", "channels": 6})(torch.zeros(1, 6, 66, 200)).shape == (1, 1)
    with pytest.raises(ValueError, match="6n \\+ 2"):
        build_model({"name": "resnet", "depth": 21})
    with pytest.raises(ValueError, match=r"input_shape \[48, 144\] is too small for PilotNet"):
        build_model({"name": "pilotnet", "input_shape": [48, 144]})


def test_the_seed001_cnn_can_start_as_keras_builds_it():
    spec = {"name": "atari_cnn", "input_shape": [80, 80], "outputs": 15}
    torch.manual_seed(0)
    keras = build_model({**spec, "init": "keras"})
    assert count_parameters(keras) == 1_263_791
    for layer in [*keras.features, *keras.head]:
        if hasattr(layer, "weight"):
            w = layer.weight.detach()
            fan_in, fan_out = w[0].numel(), w.shape[0] * w[0, 0].numel()
            bound = (6.0 / (fan_in + fan_out)) ** 0.5  # Glorot uniform
            assert 0.9 * bound < float(w.abs().max()) <= bound
            assert not layer.bias.any()
    torch.manual_seed(0)
    assert build_model(spec).head[2].bias.any()  # PyTorch's own initialisation by default
    with pytest.raises(ValueError, match="init 'he'"):
        build_model({**spec, "init": "he"})


def test_tiny_pilotnet_overfits_a_tiny_dataset_and_resumes(small_recording, tmp_path):
    common = dict(data=[str(small_recording)], cameras=["center"], augment=False, balance="none", lr=1e-3,
                  weight_decay=0.0, patience=50, val_fraction=0.5, cache_dir=str(tmp_path / "cache"), eval_suites=[],
                  threads=1)
    result = learn.run(learn.make_config("bc", epochs=25, **common), tmp_path / "run")
    rows = RunDir(result.out).metrics()
    assert rows[-1]["train_loss"] < 0.35 * rows[0]["train_loss"], [r["train_loss"] for r in rows]
    split = learn.run(learn.make_config("bc", epochs=10, **common), tmp_path / "split")
    with pytest.raises(learn.ConfigError, match="lr was 0.001, now 0.01"):  # not silently ignored
        learn.run(learn.make_config("bc", epochs=25, **{**common, "lr": 1e-2}), tmp_path / "split", resume=True)
    resumed = learn.run(learn.make_config("bc", epochs=25, **common), tmp_path / "split", resume=True)
    assert [r["train_loss"] for r in RunDir(resumed.out).metrics()] == [r["train_loss"] for r in rows]
    assert split.result["epochs"] == 10 and resumed.result["epochs"] == 25
    assert resumed.result["offline"] == result.result["offline"]


def test_the_batch_norm_diagnosis_measures_what_the_run_measured(small_recording, tmp_path):
    """docs/bn_statistics.py on a run with batch norm: with the run's own statistics, on every
    row of the test drive, it gives the run's test MAE; recomputing them changes the figure."""
    import subprocess
    import sys
    from pathlib import Path

    test = tmp_path / "test_drive"
    record(PurePursuit("continuous"), test, style="circuit", tracks=[2003], camera_shape=(80, 160), max_steps=25)
    result = learn.run(learn.make_config("bc", data=[str(small_recording)], cameras=["center"], epochs=2, patience=50,
                                         model={"name": "vgg", "width": 0.125}, val_fraction=0.5, test_data=[str(test)],
                                         cache_dir=str(tmp_path / "cache"), eval_suites=[], threads=1), tmp_path / "run")
    script = Path(__file__).resolve().parent.parent / "docs" / "bn_statistics.py"
    p = subprocess.run([sys.executable, str(script), str(tmp_path / "run"), "--rows=25", "--train-rows=40"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert "25 test rows" in lines[0] and "40 training rows" in lines[0] and len(lines) == 4
    last, kept = ([float(x) for x in line.strip("| ").split(" | ")[1:]] for line in lines[2:])
    assert kept[0] == pytest.approx(result.result["offline"]["mae"], abs=1e-3)  # rounded to 3 decimals
    assert kept[2] != kept[0] and all(v > 0 for v in last + kept)
    bad = subprocess.run([sys.executable, str(script), str(tmp_path)], capture_output=True, text=True)
    assert bad.returncode != 0 and "no checkpoints/last.pkl" in bad.stderr


def test_bad_data_leaves_nothing_and_the_run_can_start_again(small_recording, tmp_path):
    out = tmp_path / "bc"
    with pytest.raises(ValueError, match="neither a Udacity dataset"):
        learn.run(learn.make_config("bc", data=[str(tmp_path / "missing")], eval_suites=[]), out)
    assert not out.exists()
    result = learn.run(learn.make_config("bc", data=[str(small_recording)], epochs=1, cameras=["center"],
                                         cache_dir=str(tmp_path / "cache"), eval_suites=[]), out)
    assert result.result["epochs"] == 1


@pytest.mark.slow  # over a minute; bc's CLI runs by default in test_learn_api
def test_cli_trains_a_driver_that_drives_in_eval(small_recording, tmp_path):
    out = tmp_path / "bc"
    test = tmp_path / "test_drive"  # the reported offline metrics: a drive on a track nothing else uses
    record(PurePursuit("continuous"), test, style="circuit", tracks=[2003], camera_shape=(80, 160), max_steps=25)
    proc = cli("train", "bc", "--data", str(small_recording), "--out", str(out), "--epochs", "2",
               "--test-data", str(test), "--eval-suite", "circuit/val", "--json")
    data = json.loads(proc.stdout)
    assert data["epochs"] == 2 and data["offline"]["rows"] == 25 and "circuit/val" in data["eval"]
    assert data["selection_offline"]["mae"] is not None  # the held-out drives that chose the epoch, named as such
    assert data["tracks"]["report"]["test_data"] == {"circuit": [[2003, 2003]]}
    assert json.loads((out / "offline.json").read_text()) == {"test": data["offline"], "selection": data["selection_offline"]}
    assert json.loads((out / "result.json").read_text()) == data
    for name in ("driver.pt", "config.yaml", "metrics.jsonl", "learning_curve.png", "offline.json"):
        assert (out / name).is_file(), name
    drv = load_driver(out)
    assert drv.preprocessing.jpeg_quality == 90 and drv.camera_shape == (80, 160)
    ev = cli("eval", str(out), "--suite", "circuit/val", "--json")
    assert json.loads(ev.stdout)["summary"]["mlhp_mean"] is not None
    bad = cli("train", "bc", "--data", str(tmp_path / "missing"), "--out", str(tmp_path / "x"), check=False)
    assert bad.returncode == 2 and "neither a Udacity dataset" in bad.stderr


def test_human_driver_keys_and_recording(tmp_path, monkeypatch):
    pygame = pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    monkeypatch.setenv("SDL_AUDIODRIVER", "dummy")
    from drivelab.drivers.human import HumanDriver

    human = HumanDriver(joystick=False)
    human.reset(1)
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_RIGHT))
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_UP))
    a1 = human.act(None)
    a2 = human.act(None)
    assert 0 < a1[0, 0] < a2[0, 0] <= 1 and a2[0, 1] == 1.0
    pygame.event.post(pygame.event.Event(pygame.KEYUP, key=pygame.K_RIGHT))
    for _ in range(20):
        a = human.act(None)
    assert a[0, 0] == 0.0  # released keys spring the steering back

    calls = {"n": 0}

    def show_then_quit(obs, info):
        human.show(obs, info)
        calls["n"] += 1
        if calls["n"] == 8:
            pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_ESCAPE))

    summary = record(human, tmp_path / "human", laps=1, camera_shape=(40, 80), max_steps=100, frame_hook=show_then_quit)
    # the hook shows each frame before the driver answers it: Esc comes with the 8th frame, whose step
    # writes nothing, so the 7 frames before it are kept
    assert summary["rows"] == 7 and len(read_udacity(tmp_path / "human")) == 7


class _Cut(Exception):
    """The end of a working session, as a run sees it."""


def test_a_run_cut_off_within_an_epoch_resumes_from_that_step_to_the_uninterrupted_numbers(small_recording, tmp_path):
    """With augmentation and dropout (both drawn per step), a run stopped after a step of
    its second epoch goes on from the checkpoint taken there, not from the epoch's start."""
    common = dict(data=[str(small_recording)], cameras=["center"], balance="none", batch_size=8, epochs=3,
                  model={"name": "pilotnet", "dropout": 0.3}, val_fraction=0.5, cache_dir=str(tmp_path / "cache"),
                  eval_suites=[], threads=1)
    whole = learn.run(learn.make_config("bc", **common), tmp_path / "whole")
    n = whole.result["n_train"]
    assert n > 24  # several steps an epoch
    cut_at = n + 16  # two steps into the second epoch

    def stop(done, total, status):
        if status.startswith("epoch") and done == cut_at:
            raise _Cut

    config = learn.make_config("bc", checkpoint_minutes=1e-9, **common)  # a checkpoint after every step
    with pytest.raises(_Cut):
        learn.run(config, tmp_path / "cut", progress=stop)
    ck = RunDir(tmp_path / "cut").load_checkpoint()
    assert ck["epoch"] == 1 and ck["within_epoch"]["seen"] == 8  # the step before the cut
    seen = []
    resumed = learn.run(config, tmp_path / "cut", resume=True,
                        progress=lambda done, total, status: status.startswith("epoch") and seen.append(done))
    assert seen[0] == n + 16  # on from the step after the checkpoint: no step of the second epoch taken again
    strip = ("images_per_s", "elapsed_s")
    assert [{k: v for k, v in r.items() if k not in strip} for r in RunDir(resumed.out).metrics()] == \
        [{k: v for k, v in r.items() if k not in strip} for r in RunDir(whole.out).metrics()]
    assert resumed.result["selection_offline"] == whole.result["selection_offline"]


def test_a_run_cut_off_after_training_resumes_without_predicting_its_drives_again(small_recording, tmp_path,
                                                                                  monkeypatch):
    """The kept epoch's offline metrics are measured once: a run cut off in its evaluation
    (no result.json yet) takes them from its checkpoint when it goes on."""
    import drivelab.learn.bc as bc

    test = tmp_path / "test_drive"
    record(PurePursuit("continuous"), test, style="circuit", tracks=[2003], camera_shape=(80, 160), max_steps=25)
    common = dict(data=[str(small_recording)], cameras=["center"], epochs=2, patience=50, val_fraction=0.5,
                  test_data=[str(test)], cache_dir=str(tmp_path / "cache"), eval_suites=[], threads=1)
    config = learn.make_config("bc", **common)
    whole = learn.run(config, tmp_path / "run")
    offline = (tmp_path / "run" / "offline.json").read_text()
    (tmp_path / "run" / "result.json").unlink()
    (tmp_path / "run" / "offline.json").unlink()
    calls = []
    real = bc.predict
    monkeypatch.setattr(bc, "predict", lambda *a, **k: calls.append(1) or real(*a, **k))
    resumed = learn.run(config, tmp_path / "run", resume=True)
    assert calls == [] and (tmp_path / "run" / "offline.json").read_text() == offline
    assert (resumed.result["offline"], resumed.result["selection_offline"]) == \
        (whole.result["offline"], whole.result["selection_offline"])
    more = learn.run(learn.make_config("bc", **{**common, "epochs": 3}), tmp_path / "run", resume=True)
    assert calls and more.result["epochs"] == 3  # an epoch more: measured again on the (maybe new) kept epoch
