"""Population evaluation: genomes, batched networks, rollouts and the three backends."""

import time

import numpy as np
import pytest
import torch

from drivelab.parallel import (BatchedPolicy, FlatParams, Genome, PolicySpec, RolloutTask, make_evaluator,
                               noise, rollout)

MLP = PolicySpec({"name": "mlp", "sizes": [16, 8, 1]}, obs_mode=("rays", "proprio"), action_mode="steer")
CNN = PolicySpec({"name": "atari_cnn", "input_shape": [40, 40]}, obs_mode="camera", action_mode="discrete",
                 camera_shape=(40, 40))
TASK = RolloutTask("road", (0, 1), (5, 6), 150, random_start=True)


def test_noise_is_keyed_by_seed():
    assert np.array_equal(noise(3, 100), noise(3, 100))
    assert not np.array_equal(noise(3, 100), noise(4, 100))
    assert noise(3, 100).dtype == np.float32


def test_genome_chain_materialises_to_the_sum_of_its_noise():
    flat = FlatParams(MLP.model)
    g = Genome(init_seed=7).mutated(11, 0.1).mutated(12, -0.05)
    expect = flat.initial(7) + np.float32(0.1) * noise(11, flat.dim) + np.float32(-0.05) * noise(12, flat.dim)
    assert np.array_equal(flat.materialize(g), expect)
    cache = {}
    assert np.array_equal(flat.materialize(g, cache=cache), expect)
    assert Genome(init_seed=7).mutated(11, 0.1) in cache  # the parent was kept for the next child
    assert Genome.from_list(g.to_list()) == g
    centre = np.ones((1, flat.dim), np.float32)
    assert np.array_equal(flat.materialize(Genome(base=0).mutated(1, 0.5), centre), 1 + np.float32(0.5) * noise(1, flat.dim))
    with pytest.raises(ValueError, match="exactly one"):
        Genome(init_seed=1, base=0)
    with pytest.raises(ValueError, match="vector 0"):
        flat.materialize(Genome(base=0))


def test_flat_params_round_trip_through_the_module():
    flat = FlatParams(MLP.model)
    theta = flat.initial(3)
    model = MLP.driver(theta).model
    assert np.array_equal(flat.flatten(model), theta)
    assert flat.initial(3).tobytes() == theta.tobytes()  # seeded init is deterministic


@pytest.mark.parametrize("spec,shape", [(MLP, (16,)), (CNN, (3, 40, 40))])
def test_batched_networks_match_each_individuals_own_module(spec, shape):
    policy = BatchedPolicy(spec)
    thetas = np.stack([policy.flat.initial(s) for s in range(3)])
    x = torch.rand(3 * 2, *shape)
    out = policy.bind(torch.from_numpy(thetas))([x])
    for i in range(3):
        own = spec.driver(thetas[i]).model(x[2 * i:2 * i + 2])
        torch.testing.assert_close(out[i], own, rtol=1e-4, atol=1e-5)


def test_fitness_does_not_depend_on_chunking_or_company():
    policy = BatchedPolicy(MLP)
    thetas = np.stack([policy.flat.initial(s) for s in range(10)])
    whole = rollout(policy, thetas, TASK, chunk=4)
    assert np.array_equal(rollout(policy, thetas[4:8], TASK, chunk=4).fitness, whole.fitness[4:8])
    assert np.array_equal(rollout(policy, thetas[:3], TASK, chunk=4).fitness, whole.fitness[:3])
    assert np.array_equal(rollout(policy, thetas, TASK, chunk=4).fitness, whole.fitness)  # and repeatable
    assert whole.returns.shape == (10, 2) and (whole.steps > 0).all()


def test_a_diverged_individual_fails_alone():
    policy = BatchedPolicy(MLP)
    thetas = np.stack([policy.flat.initial(s) for s in range(4)])
    clean = rollout(policy, thetas, TASK, chunk=4)
    thetas[1, 3] = np.nan
    thetas[2, -9:] = 3.4e38  # finite weights (the output layer's) whose outputs overflow
    res = rollout(policy, thetas, TASK, chunk=4)
    assert res.failed.tolist() == [False, True, True, False]
    assert np.isneginf(res.fitness[1]) and np.isneginf(res.fitness[2])
    assert res.fitness[0] == clean.fitness[0] and res.fitness[3] == clean.fitness[3]


def test_the_individuals_still_driving_are_packed_into_fewer_calls():
    """One driving individual in each of three chunks: after the first step they share one
    batched call (chunk 4: three and a padding copy), and drive as they do alone."""
    policy = BatchedPolicy(MLP)
    thetas = np.stack([policy.flat.initial(s) for s in range(12)])
    alone = rollout(policy, thetas[[0, 4, 8]], TASK, chunk=4)
    thetas[[1, 2, 3, 5, 6, 7, 9, 10, 11]] = np.nan  # failed from the start: never driven
    calls, bind = [0], policy.bind

    def counting(t, stats=None):
        forward = bind(t, stats)

        def call(inputs):
            calls[0] += 1
            return forward(inputs)
        return call

    policy.bind = counting
    res = rollout(policy, thetas, TASK, chunk=4)
    assert res.fitness[[0, 4, 8]].tolist() == alone.fitness.tolist()
    # one call a step (the drive lasts its longest episode); unpacked, each of the three chunks is called
    assert calls[0] <= res.steps[[0, 4, 8]].max() <= 2 * calls[0]


def test_camera_population_rollout_runs_batched():
    policy = BatchedPolicy(CNN)
    thetas = np.stack([policy.flat.initial(s) for s in range(3)])
    task = RolloutTask("road", (0,), (1,), 40, cte_limit=1.75)
    a = rollout(policy, thetas, task, chunk=2)
    b = rollout(policy, thetas[1:], task, chunk=2)
    assert np.array_equal(a.fitness[1:], b.fitness)


def _backend_results(backends):
    genomes = [Genome(init_seed=i) for i in range(6)] + [Genome(base=0).mutated(5, 0.1),
                                                         Genome(init_seed=3).mutated(7, 0.1).mutated(8, 0.1)]
    centre = FlatParams(MLP.model).initial(99)[None]
    results = {}
    for backend in backends:
        ev = make_evaluator(backend, MLP, chunk=3, workers=2)
        try:
            results[backend] = ev.evaluate(genomes, centre, TASK)
            again = ev.evaluate(genomes, centre, TASK)  # workers' caches and banks keep no state that matters
            assert np.array_equal(again.fitness, results[backend].fitness)
        finally:
            ev.close()
    return results


def test_local_and_process_pool_give_the_same_fitnesses():
    results = _backend_results(("local", "pool"))
    assert np.array_equal(results["local"].fitness, results["pool"].fitness)
    assert np.array_equal(results["local"].steps, results["pool"].steps)


def test_ray_gives_the_local_fitnesses():
    ray = pytest.importorskip("ray", reason="the ray backend needs Ray (extra 'ray')")
    from drivelab.parallel.cluster import ray_init

    t0 = time.monotonic()
    with pytest.raises(RuntimeError, match="--address 127.0.0.1:1: no Ray cluster answers there"):
        ray_init("127.0.0.1:1")  # a wrong address: said at once, not after Ray's 100 s of retries
    assert time.monotonic() - t0 < 30
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        with pytest.raises(ValueError, match="--workers 4 with 1 thread\\(s\\) each need 4 CPUs and the Ray cluster "
                                             "has 2: Ray would wait for them forever; use --workers 2 or fewer"):
            make_evaluator("ray", MLP, workers=4, threads=1)
        results = _backend_results(("local", "ray"))
    finally:
        ray.shutdown()
    assert np.array_equal(results["local"].fitness, results["ray"].fitness)
    assert np.array_equal(results["local"].steps, results["ray"].steps)


@pytest.mark.parametrize("backend", ["local", "pool"])
def test_map_tasks_stops_between_items_when_asked(backend):
    from drivelab.parallel.tasks import map_tasks

    done = []
    out = map_tasks(abs, [-1, -2, -3, -4], backend, workers=1, on_done=lambda i, r: done.append(r),
                    stop=lambda: len(done) >= 2)
    assert out == done == [1, 2]
    assert map_tasks(abs, [-1, -2, -3], backend, workers=1) == [1, 2, 3]


def _after_marker(item):
    """Task for the map below: the first waits (up to a minute) for the last one's marker file."""
    marker, i, last = item
    if i == 0:
        deadline = time.monotonic() + 60
        while not marker.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        return marker.exists()
    if i == last:
        marker.touch()
    return i


def test_a_slow_task_does_not_hold_back_the_free_workers(tmp_path):
    from drivelab.parallel.tasks import map_tasks

    items = [(tmp_path / "marker", i, 3) for i in range(4)]
    seen = []
    out = map_tasks(_after_marker, items, "pool", workers=2, on_done=lambda i, r: seen.append(i))
    assert out == [True, 1, 2, 3]  # item 0 saw item 3 run beside it: its slot was not left idle
    assert seen[-1] == 0


def test_unknown_backend_is_named():
    with pytest.raises(ValueError, match="unknown backend 'mpi'"):
        make_evaluator("mpi", MLP)
