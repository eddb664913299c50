"""Virtual batch normalization for the neuroevolution CNN (Salimans et al. 2017)."""

import pickle

import numpy as np
import pytest
import torch

from drivelab import learn
from drivelab.drivers.saved import load_driver
from drivelab.learn import ConfigError
from drivelab.learn.evolution import collect_reference
from drivelab.models import AtariCNN, build_model, count_parameters
from drivelab.models.atari import VirtualBatchNorm
from drivelab.parallel import BatchedPolicy, Genome, PolicySpec, RolloutTask, make_evaluator, rollout

MODEL = {"name": "atari_cnn", "input_shape": [40, 40], "vbn": 16}
REFERENCE = np.random.default_rng(0).integers(0, 256, size=(16, 3, 40, 40), dtype=np.uint8)
SPEC = PolicySpec(MODEL, obs_mode="camera", action_mode="discrete", camera_shape=(40, 40), reference=REFERENCE)
TASK = RolloutTask("road", (0, 1), (5, 6), 60, random_start=True)


def test_vbn_is_off_by_default_and_leaves_the_network_as_it_was():
    plain = AtariCNN()
    assert [n for n, _ in plain.named_parameters()] == [
        "features.0.weight", "features.0.bias", "features.2.weight", "features.2.bias", "features.4.weight",
        "features.4.bias", "head.0.weight", "head.0.bias", "head.2.weight", "head.2.bias"]
    assert count_parameters(plain) == 1_263_791 and not list(plain.buffers())
    with_vbn = AtariCNN(vbn=128)
    assert count_parameters(with_vbn) == 1_263_791 + 2 * (32 + 64 + 64 + 512)  # a scale and a shift per channel
    assert with_vbn.reference.shape == (128, 3, 80, 80) and with_vbn.reference.dtype == torch.uint8


def test_the_statistics_standardise_the_reference_batch_at_every_layer():
    model = build_model({**MODEL, "init": "torch"})
    model.set_reference(torch.from_numpy(REFERENCE))
    seen = []
    hooks = [m.register_forward_hook(lambda m, i, out: seen.append(out)) for m in model.modules()
             if isinstance(m, VirtualBatchNorm)]
    with torch.no_grad():
        model(torch.from_numpy(REFERENCE).float() / 255)
    for h in hooks:
        h.remove()
    assert len(seen) == 4
    for out in seen:  # scale 1, shift 0 at initialisation: each channel has mean 0 and variance 1
        mean, var = VirtualBatchNorm.moments(out)
        torch.testing.assert_close(mean, torch.zeros_like(mean), atol=1e-4, rtol=0)
        assert (var[var > 0] - 1).abs().max() < 1e-2  # a channel the ReLU before killed stays 0


def test_batched_vbn_networks_match_each_individuals_own_module():
    policy = BatchedPolicy(SPEC)
    thetas = np.stack([policy.flat.materialize(Genome(init_seed=s).mutated(s, 0.05)) for s in range(3)])
    theta_t = torch.from_numpy(thetas)
    stats = policy.statistics(theta_t)
    x = torch.rand(3 * 2, 3, 40, 40)
    out = policy.bind(theta_t, stats)([x])
    for i in range(3):
        own = SPEC.driver(thetas[i]).model  # its own statistics, measured through its own weights
        for name, value in own.reference_statistics().items():
            torch.testing.assert_close(stats[name][i], value, rtol=1e-4, atol=1e-6)
        torch.testing.assert_close(out[i], own(x[2 * i:2 * i + 2]), rtol=1e-4, atol=1e-4)
    # the statistics belong to the weights: other weights, other statistics, other outputs
    assert not torch.allclose(stats["head.1.mean"][0], stats["head.1.mean"][1])


def test_vbn_fitness_does_not_depend_on_chunking_company_or_backend():
    policy = BatchedPolicy(SPEC)
    thetas = np.stack([policy.flat.initial(s) for s in range(6)])
    whole = rollout(policy, thetas, TASK, chunk=2)
    assert np.array_equal(rollout(policy, thetas[2:4], TASK, chunk=2).fitness, whole.fitness[2:4])
    genomes = [Genome(init_seed=s) for s in range(6)]
    local = make_evaluator("local", SPEC, chunk=2, threads=1).evaluate(genomes, None, TASK)
    pool = make_evaluator("pool", SPEC, chunk=2, workers=2, threads=1)
    try:
        pooled = pool.evaluate(genomes, None, TASK)
    finally:
        pool.close()
    assert np.array_equal(local.fitness, whole.fitness) and np.array_equal(pooled.fitness, local.fitness)
    plain = rollout(BatchedPolicy(PolicySpec({**MODEL, "vbn": 0}, "camera", "discrete", (40, 40))),
                    thetas[:, :policy.dim - 2 * (32 + 64 + 64 + 512)], TASK, chunk=2)
    assert not np.array_equal(plain.fitness, whole.fitness)  # normalising changes what the networks do


def _vbn_config(budget, **kw):
    return learn.make_config("es", preset="seed001", budget_steps=budget, pop=4, episode_steps=40, chunk=2,
                             selection={"episodes": 1, "steps": 40}, eval_suites=[],
                             eval_pictures=False, policy={"model": MODEL, "camera_shape": [40, 40]}, **kw)


def test_a_run_collects_its_reference_once_keeps_it_and_resumes_as_if_never_stopped(tmp_path):
    whole = learn.run(_vbn_config(2_000), tmp_path / "whole")
    checkpoint = pickle.loads((tmp_path / "whole" / "checkpoints" / "last.pkl").read_bytes())
    reference = checkpoint["reference"]
    assert reference.shape == (16, 3, 40, 40) and reference.dtype == np.uint8 and reference.std() > 0
    # the driver file keeps the frames and its statistics: loaded, it acts as trained
    loaded = load_driver(tmp_path / "whole", action_mode="discrete").model
    assert np.array_equal(loaded.reference.numpy(), reference)
    for name, value in loaded.reference_statistics().items():
        torch.testing.assert_close(dict(loaded.named_buffers())[name], value)
    learn.run(_vbn_config(1_200), tmp_path / "split")
    resumed = learn.run(_vbn_config(2_000), tmp_path / "split", resume=True)
    assert np.array_equal(pickle.loads((tmp_path / "split" / "checkpoints" / "last.pkl").read_bytes())["reference"],
                          reference)  # collected once, by the seed, and kept across the resume
    for key in ("generations", "steps", "best_val"):
        assert resumed.result[key] == whole.result[key], key
    frames, steps = collect_reference(_vbn_config(1_000))
    assert np.array_equal(frames, reference) and 16 <= steps <= 16 * 40  # one frame of each of 16 cars' episodes
    assert not np.array_equal(collect_reference(_vbn_config(1_000, seed=1))[0], reference)


def test_bad_vbn_settings_are_refused_by_name():
    for bad in (1, -4, True, 2.5):
        with pytest.raises(ValueError, match="vbn"):
            AtariCNN(vbn=bad)
    with pytest.raises(ValueError, match="vbn > 0"):
        AtariCNN().set_reference(torch.zeros(2, 3, 80, 80, dtype=torch.uint8))
    with pytest.raises(ValueError, match=r"reference frames \(2, 3, 80, 80\).*expected uint8 \(4, 3, 80, 80\)"):
        AtariCNN(vbn=4).set_reference(torch.zeros(2, 3, 80, 80, dtype=torch.uint8))
    with pytest.raises(ConfigError, match="model.vbn"):
        learn.make_config("ddqn", preset="seed001", budget_steps=100,
                          model={"name": "atari_cnn", "input_shape": [80, 80], "outputs": 15, "vbn": 8})
