"""AGBC: the genome's invariants under every operator, decoding, the cache, the search, resume."""

import json
import time

import numpy as np
import pytest
import torch

from drivelab import learn
from drivelab.learn import agbc
from drivelab.learn.rundir import RunDir
from drivelab.models import build_model, count_macs
from drivelab.models.agbc import GenomeCNN, channel_chain, check, macs, max_pools, parse
from tests.conftest import without_timings

SHAPES = [(66, 200), (33, 100), (8, 8), (200, 66), (3, 40)]


def config_for(shape, **kw):
    return learn.make_config("agbc", data=["x"], input_shape=list(shape), **kw)


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: "x".join(map(str, s)))
def test_every_operator_sequence_keeps_the_invariants(shape):
    config = config_for(shape)
    rng = np.random.default_rng(sum(shape))
    genome = agbc.random_genome(config, rng)
    for step in range(3000):
        r = rng.random()
        if r < 0.4:
            genome = agbc.mutate(genome, shape, rng)
        elif r < 0.8:
            genome = agbc.crossover(genome, agbc.random_genome(config, rng), shape, rng)[int(rng.random() < 0.5)]
        else:
            genome = agbc.random_genome(config, rng)
        check(genome, shape)  # raises on a broken invariant
        assert sum(u.startswith("P") for u in genome) <= max_pools(shape)
        chain = channel_chain(genome)
        assert chain[0][0] == 3 and all(a[1] == b[0] for a, b in zip(chain, chain[1:]))
        if len(genome) > 40:  # mutation mostly adds: start afresh now and then
            genome = agbc.random_genome(config, rng)


def test_max_pools_follows_the_smaller_side():
    assert max_pools((66, 200)) == 6 and max_pools((33, 100)) == 5 and max_pools((1, 50)) == 0


@pytest.mark.parametrize("shape", [(66, 200), (33, 100)])
def test_random_genomes_decode_and_run_with_their_own_weights(shape):
    config = config_for(shape)
    rng = np.random.default_rng(1)
    for _ in range(5):
        g = "-".join(agbc.random_genome(config, rng))
        net = build_model({"name": "agbc", "genome": g, "input_shape": list(shape), "channels": 3, "outputs": 1})
        assert net(torch.zeros(2, 3, *shape)).shape == (2, 1)
    twin = GenomeCNN("S64-S64-Pmax-S64", shape)
    convs = [m.conv1.weight for m in twin.features if hasattr(m, "conv1")]
    assert len(convs) == 3 and len({c.data_ptr() for c in convs}) == 3  # the reference code's weight sharing: gone
    assert not torch.equal(convs[1], convs[2])


@pytest.mark.parametrize("genome", ["S32", "S64-S64-Pmax-S128", "Pavg-S32-Pmax-S256-Pavg-S512-S32", "S512-Pmax-Pmax-S64"])
@pytest.mark.parametrize("shape", [(66, 200), (33, 100), (13, 37)])
def test_a_genomes_cost_is_what_its_network_computes(genome, shape):
    assert macs(parse(genome), shape) == count_macs(GenomeCNN(genome, shape), torch.zeros(1, 3, *shape))


@pytest.mark.parametrize("genome, message", [("S65", "unit 'S65'"), ("S64-Pfoo", "unit 'Pfoo'"),
                                             ("Pmax-Pavg", "no skip unit")])
def test_bad_genomes_are_named(genome, message):
    with pytest.raises(ValueError, match=message):
        check(parse(genome), (66, 200))
    with pytest.raises(ValueError, match="7 pool units"):
        GenomeCNN("S32-" + "-".join(["Pmax"] * 7), (66, 200))


def test_cache_keys_and_the_append_only_file(tmp_path):
    rec = agbc.recipe(config_for((33, 100)))
    k = agbc.cache_key("S64", rec, "d1")
    assert k != agbc.cache_key("S128", rec, "d1") and k != agbc.cache_key("S64", rec, "d2")
    assert k != agbc.cache_key("S64", {**rec, "proxy_epochs": 3}, "d1") and len(k) == 56
    cache = agbc.FitnessCache(tmp_path / "c.jsonl")
    cache.add({"key": k, "genome": "S64", "mae": 0.1, "accuracy": 0.5, "error": None})
    cache.add({"key": "f", "genome": "S512", "mae": None, "accuracy": None, "error": "OutOfMemoryError: CUDA"})
    with open(tmp_path / "c.jsonl", "a") as f:
        f.write('{"key": "cut')  # a crash mid-line
    again = agbc.FitnessCache(tmp_path / "c.jsonl")
    assert again.get(k)["mae"] == 0.1 and again.get("f")["error"].startswith("OutOfMemoryError")
    assert agbc.score(again.get("f"), "mae") == float("-inf") and agbc.score(again.get(k), "mae") == -0.1


@pytest.fixture(scope="module")
def drives(tmp_path_factory):
    from drivelab.data.record import record
    from drivelab.drivers import PurePursuit

    root = tmp_path_factory.mktemp("agbc")
    record(PurePursuit("continuous"), root / "rec", style="circuit", laps=3, camera_shape=(80, 160), max_steps=40,
           seed=3)
    return root / "rec"


TINY = dict(pop=4, min_units=1, max_units=3, input_shape=[12, 36], proxy_epochs=1, proxy_rows=60, batch_size=32,
            final_epochs=1, eval_suites=[], threads=1)  # one torch thread: sums that do not depend on the load


def test_search_resume_and_cache(drives, tmp_path):
    whole = learn.run(learn.make_config("agbc", data=[str(drives)], generations=2, **TINY), tmp_path / "whole")
    learn.run(learn.make_config("agbc", data=[str(drives)], generations=1, **TINY), tmp_path / "part")
    part = learn.run(learn.make_config("agbc", resume_from=tmp_path / "part", generations=2), tmp_path / "part",
                     resume=True)
    assert whole.result["best_genome"] == part.result["best_genome"]
    assert without_timings(RunDir(tmp_path / "whole").metrics()) == without_timings(RunDir(tmp_path / "part").metrics())
    lines = (tmp_path / "whole" / "cache.jsonl").read_text().splitlines()
    assert len(lines) == whole.result["trained"] and len({json.loads(x)["genome"] for x in lines}) == len(lines)
    assert (tmp_path / "whole" / "architecture.png").stat().st_size > 0
    assert whole.driver.model_spec["name"] == "agbc" and whole.driver.model_spec["genome"] == whole.result["best_genome"]
    # the search and the final epoch are chosen on different drives (3 laps: one each, and one more to train)
    search, final = whole.result["drives"]["search"], whole.result["drives"]["final_selection"]
    assert len(search) == len(final) == 1 and not set(search) & set(final)
    assert whole.result["offline"] is None and whole.result["selection_offline"]["mae"] is not None  # no test drive
    from drivelab.learn.agbc import final_selection_drives

    with pytest.raises(ValueError, match="AGBC needs at least 3 drives"):
        final_selection_drives(np.array([0, 0, 1, 1]), np.array([0, 1]), 0.2, 0)
    # a second search with the same cache, recipe and data trains nothing it has seen
    again = learn.run(learn.make_config("agbc", data=[str(drives)], generations=2,
                                        cache=str(tmp_path / "whole" / "cache.jsonl"), **TINY), tmp_path / "again")
    assert again.result["trained"] == 0 and again.result["cache_hit_rate"] == 1.0
    assert again.result["best_genome"] == whole.result["best_genome"]
    # the driver file rebuilds the searched network
    from drivelab.drivers.saved import load_driver

    assert load_driver(tmp_path / "whole").model.genome == whole.result["best_genome"]


def test_a_search_cut_off_in_its_first_generation_starts_again_from_its_cache(drives, tmp_path, monkeypatch):
    original, calls = agbc.FitnessCache.add, []

    def crash_after_two(self, entry):  # the process dies after two genomes of generation 1 (before any checkpoint)
        original(self, entry)
        calls.append(entry["genome"])
        if len(calls) == 2:
            raise KeyboardInterrupt

    monkeypatch.setattr(agbc.FitnessCache, "add", crash_after_two)
    config = learn.make_config("agbc", data=[str(drives)], generations=1, **TINY)
    with pytest.raises(KeyboardInterrupt):
        learn.run(config, tmp_path / "cut")
    assert sorted(p.name for p in (tmp_path / "cut").iterdir()) == ["cache.jsonl"]  # the trained genomes are kept
    monkeypatch.setattr(agbc.FitnessCache, "add", original)
    again = learn.run(config, tmp_path / "cut").result  # a fresh start is allowed, and trains neither again
    lines = [json.loads(x)["genome"] for x in (tmp_path / "cut" / "cache.jsonl").read_text().splitlines()]
    assert again["cache_hits"] == 2 and lines[:2] == calls and len(lines) == len(set(lines)) == again["trained"] + 2


def test_a_minute_budget_stops_the_search_between_two_genomes(drives, tmp_path, monkeypatch):
    original, lines = agbc.proxy_fitness, []

    def slow(task):  # each training takes over the whole budget (0.3 s): one genome, then time is up
        time.sleep(0.5)
        return original(task)

    monkeypatch.setattr(agbc, "proxy_fitness", slow)
    config = learn.make_config("agbc", data=[str(drives)], generations=2, budget_minutes=0.005, **TINY)
    result = learn.run(config, tmp_path / "short", log=lines.append).result
    trained = [json.loads(x)["genome"] for x in (tmp_path / "short" / "cache.jsonl").read_text().splitlines()]
    assert result["trained"] == len(trained) == 1 and result["best_genome"] == trained[0]
    assert any("budget ran out after 1 of 4 trainings" in line for line in lines)
    assert RunDir(tmp_path / "short").metrics() == []  # a part of a generation is no row
    assert learn.make_config("agbc", data=[str(drives)]).max_macs == 1e9  # a random genome is capped by default


def test_random_search_and_a_failed_training(drives, tmp_path, monkeypatch):
    original = GenomeCNN.forward

    def fail_wide(self, image):  # stands in for running out of GPU memory, which this machine cannot
        if "S512" in self.genome or "S256" in self.genome:
            raise torch.cuda.OutOfMemoryError("CUDA out of memory (the test's stand-in)")
        return original(self, image)

    monkeypatch.setattr(GenomeCNN, "forward", fail_wide)
    config = learn.make_config("agbc", data=[str(drives)], search="random", generations=2, seed=5,
                               **{**TINY, "pop": 6})
    result = learn.run(config, tmp_path / "rs").result
    entries = [json.loads(x) for x in (tmp_path / "rs" / "cache.jsonl").read_text().splitlines()]
    failed = [e for e in entries if e["error"]]
    assert failed and all("OutOfMemoryError" in e["error"] and e["mae"] is None for e in failed)
    assert "S512" not in result["best_genome"] and "S256" not in result["best_genome"]


def test_genomes_over_the_cost_budget_are_never_trained(drives, tmp_path):
    cap = 12 * 36 * (9 * 3 * 64 + 9 * 64 * 64 + 3 * 64) + 64  # S64 at full size fits; wider or deeper may not
    config = learn.make_config("agbc", data=[str(drives)], generations=2, seed=2, max_macs=cap, **{**TINY, "pop": 6})
    result = learn.run(config, tmp_path / "capped").result
    trained = [json.loads(x)["genome"] for x in (tmp_path / "capped" / "cache.jsonl").read_text().splitlines()]
    assert result["over_budget"] > 0 and result["best_macs"] <= cap
    assert trained and all(macs(parse(g), (12, 36)) <= cap for g in trained)
    rows = RunDir(tmp_path / "capped").metrics()
    assert all(r["best_genome"] and macs(parse(r["best_genome"]), (12, 36)) <= cap for r in rows)
    # a cap nothing fits under stops with the setting named, after the search's rows are kept
    with pytest.raises(learn.ConfigError, match="max_macs"):
        learn.run(learn.make_config("agbc", data=[str(drives)], generations=1, max_macs=10, **TINY), tmp_path / "none")
    assert RunDir(tmp_path / "none").metrics()[0]["over_budget"] == TINY["pop"]


def test_redraw_over_cap_trains_a_whole_first_generation(drives, tmp_path):
    cap = 12 * 36 * (9 * 3 * 64 + 9 * 64 * 64 + 3 * 64) + 64  # as above: most random genomes are over it
    plain = learn.make_config("agbc", data=[str(drives)], max_macs=cap, input_shape=[12, 36])
    redraw = plain.model_copy(update={"redraw_over_cap": True})
    rng_a, rng_b = np.random.default_rng(3), np.random.default_rng(3)
    assert [agbc.draw_genome(plain, rng_a) for _ in range(20)] == [agbc.random_genome(plain, rng_b) for _ in range(20)]
    drawn = [agbc.draw_genome(redraw, np.random.default_rng(k)) for k in range(50)]
    assert all(macs(g, (12, 36)) <= cap for g in drawn)
    assert sum(macs(agbc.random_genome(plain, np.random.default_rng(k)), (12, 36)) > cap for k in range(50)) > 10
    config = learn.make_config("agbc", data=[str(drives)], generations=1, seed=2, max_macs=cap,
                               redraw_over_cap=True, **{**TINY, "pop": 6})
    result = learn.run(config, tmp_path / "redrawn").result
    row = RunDir(tmp_path / "redrawn").metrics()[0]
    assert result["over_budget"] == row["over_budget"] == row["failed"] == 0  # every genome drawn was trained
    with pytest.raises(learn.ConfigError, match="no random genome .* under max_macs"):
        agbc.draw_genome(redraw.model_copy(update={"max_macs": 10}), np.random.default_rng(0))


def test_pool_backend_gives_the_local_fitness(drives, tmp_path):
    from drivelab.parallel.tasks import map_tasks

    config = learn.make_config("agbc", data=[str(drives)], **TINY)
    data_rows = list(range(30))
    task = {"recipe": agbc.recipe(config), "data": [str(drives)], "jpeg_quality": 90,
            "cache_dir": str(tmp_path / "cache"), "train_rows": data_rows[:20], "val_rows": data_rows[20:],
            "device": "cpu", "genome": "S32-Pmax-S64", "key": "ab" * 28}
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # as each pool worker: torch's sums depend on the thread count
    try:
        local = agbc.proxy_fitness(task)
    finally:
        torch.set_num_threads(threads)
    pooled = map_tasks(agbc.proxy_fitness, [task, {**task, "genome": "S64", "key": "cd" * 28}], "pool", workers=2,
                       threads=1)
    assert local["error"] is None and pooled[0]["mae"] == local["mae"]
    assert pooled[1]["genome"] == "S64" and pooled[1]["error"] is None
