"""The learner interface: one registry, one library call that writes the whole run
directory, the same run through Python as through the CLI, and torch on a device."""

import json
import pickle
import subprocess
import sys

import numpy as np
import pytest
import torch

from drivelab import learn
from drivelab.learn import RunDir
from tests.conftest import cli

VOLATILE = {"out", "wall_s", "train_s", "elapsed_s", "steps_per_s", "images_per_s", "decode_s", "cache_built",
            "source",  # the commit the code was at: two runs may straddle one
            "torch_threads"}  # with threads unset, whatever count the process had


def strip(value):
    if isinstance(value, dict):
        return {k: strip(v) for k, v in value.items() if k not in VOLATILE}
    if isinstance(value, list):
        return [strip(v) for v in value]
    return value


def run_files(out):
    return sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file() and "checkpoints" not in p.parts)


def test_the_registry_is_the_one_list_of_methods():
    assert list(learn.METHODS) == ["bc", "es", "ga", "rs", "cmaes", "neat", "ddqn", "dagger", "agbc"]
    for name, method in learn.METHODS.items():
        assert method.config.model_fields["method"].default == name
        assert callable(method.load().train)
    help_text = cli("train", "--help").stdout
    for name in learn.METHODS:
        assert name in help_text


@pytest.mark.parametrize("method", ["es", *(pytest.param(m, marks=pytest.mark.slow) for m in ("ga", "rs", "cmaes"))])
def test_python_api_and_cli_write_the_same_run(method, tmp_path):
    settings = dict(budget_steps=4_000, pop=12, episode_steps=100, selection={"steps": 100, "episodes": 2}, seed=3,
                    eval_pictures=False)
    api = learn.run(learn.make_config(method, preset="rays", eval_suites=["seed001"], **settings), tmp_path / "api")
    proc = cli("train", method, "--preset", "rays", "--out", str(tmp_path / "cli"), "--budget-steps", "4000",
               "--pop", "12", "--seed", "3", "--set", "episode_steps=100", "--set", "selection.steps=100",
               "--set", "selection.episodes=2", "--eval-suite", "seed001", "--no-eval-pictures", "--json")
    printed = json.loads(proc.stdout)
    assert run_files(tmp_path / "api") == run_files(tmp_path / "cli")
    assert strip(api.result) == strip(printed)
    assert strip(RunDir(tmp_path / "api").metrics()) == strip(RunDir(tmp_path / "cli").metrics())
    assert (tmp_path / "api" / "config.yaml").read_text() == (tmp_path / "cli" / "config.yaml").read_text()
    # the three sets, disjoint: trained on road/train, selected on the first 2 val roads, reported on road/test
    assert printed["tracks"] == {"train": {"road": [[0, 999]]}, "selection": {"road": [[1000, 1001]]},
                                 "report": {"seed001": {"road": [[2000, 2019]]}}}
    assert printed["selection"] == "2 episode(s) of 100 steps on road/val, reward cte, each generation"


@pytest.mark.parametrize("method", ["es", "ddqn", "neat", "bc"])
def test_a_run_reported_on_tracks_it_learned_on_is_refused_before_any_work(method, tmp_path):
    from drivelab.data.record import record
    from drivelab.drivers import PurePursuit
    from drivelab.learn.splits import OverlapError

    if method == "bc":  # a recording made on a validation circuit, reported on circuit/val
        record(PurePursuit(), tmp_path / "rec", style="circuit", tracks=[1003], max_steps=20, camera_shape=(66, 200))
        settings, flags = {"data": [str(tmp_path / "rec")]}, ["--data", str(tmp_path / "rec")]
        suite, message = "circuit/val", "circuit tracks the run uses for train: seeds 1003 (1 of 20)"
    elif method == "neat":  # selected on the first 4 val ninety tracks, reported on all 20
        settings, flags = {"generations": 1}, ["--generations", "1"]
        suite, message = "ninety/val", "ninety tracks the run uses for selection: seeds 1000, 1001, 1002, 1003 (4 of 20)"
    else:  # selected on the first 4 val roads, reported on all 20
        settings, flags = {"preset": "rays", "budget_steps": 400}, ["--preset", "rays", "--budget-steps", "400"]
        suite, message = "road/val", "road tracks the run uses for selection: seeds 1000, 1001, 1002, 1003 (4 of 20)"
    with pytest.raises(OverlapError) as refused:
        learn.run(learn.make_config(method, **settings, eval_suites=[suite]), tmp_path / "run")
    assert message in str(refused.value)
    assert not (tmp_path / "run").exists()  # refused before anything was written
    proc = cli("train", method, "--out", str(tmp_path / "cli"), "--eval-suite", suite, *flags, check=False)
    assert proc.returncode == 2 and message in proc.stderr and not (tmp_path / "cli").exists()


def test_non_finite_settings_and_a_generation_far_over_the_budget_are_refused(tmp_path):
    for bad in ({"es": {"lr": float("inf")}}, {"sigma": float("nan")}, {"selection": {"steps": 10}, "budget_minutes": float("inf")}):
        with pytest.raises(learn.ConfigError, match="finite number"):
            learn.make_config("es", preset="rays", **bad)
    config = learn.make_config("es", preset="rays", pop=100_000_000, budget_steps=1_000, eval_suites=[])
    with pytest.raises(learn.ConfigError, match=r"one generation \(pop 100000000 x 2 episode\(s\) x 600 steps = up "
                                                r"to 120,000,000,000 steps\) is over 10 times budget_steps 1,000"):
        learn.run(config, tmp_path / "huge")
    assert not (tmp_path / "huge").exists()


def test_a_fresh_run_over_an_unstarted_one_starts_clean_and_metrics_stay_json(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "config.yaml").write_text("method: es\n")
    (out / "metrics.jsonl").write_text('{"generation": 1, "old": true}\n{"generation": 2, "old": true}\n')
    said = []
    config = learn.make_config("es", preset="rays", budget_steps=400, pop=4, episode_steps=50,
                               selection={"steps": 50, "episodes": 1}, eval_suites=[], threads=1)
    learn.run(config, out, log=said.append)
    rows = RunDir(out).metrics()
    assert rows and not any(r.get("old") for r in rows) and [r["generation"] for r in rows] == list(range(1, len(rows) + 1))
    assert any("never reached its first checkpoint" in m for m in said)
    RunDir(out).log({"generation": 9, "fitness_best": float("-inf"), "val": float("nan")})
    last = (out / "metrics.jsonl").read_text().splitlines()[-1]
    assert json.loads(last) == {"generation": 9, "fitness_best": None, "val": None}  # JSON, not -Infinity
    with (out / "metrics.jsonl").open("a") as f:
        f.write('{"generation": 10, "fitn')  # a crash mid-append
    warned = []
    assert RunDir(out, warn=warned.append).metrics()[-1]["generation"] == 9
    assert "was cut off mid-write" in warned[0]


def test_a_test_drive_on_a_training_track_is_refused(tmp_path):
    from drivelab.data.record import record
    from drivelab.drivers import PurePursuit
    from drivelab.learn.splits import OverlapError

    for name in ("train", "test"):
        record(PurePursuit(), tmp_path / name, style="circuit", tracks=[5], max_steps=10, camera_shape=(66, 200))
    config = learn.make_config("bc", data=[str(tmp_path / "train")], test_data=[str(tmp_path / "test")],
                               eval_suites=[])
    with pytest.raises(OverlapError, match=r"test_data drives circuit tracks the run uses for train: seeds 5 "):
        learn.run(config, tmp_path / "run")


def test_a_run_selects_with_its_training_reward_unless_told(tmp_path):
    from drivelab.learn.evolution import val_task

    eq2 = learn.make_config("es", preset="seed001", reward="cte_delta")
    assert val_task(eq2).reward == "cte_delta" and val_task(eq2).track_seeds == (1000, 1001)
    told = learn.make_config("es", preset="seed001", reward="cte_delta", selection={"reward": "cte", "episodes": 4})
    assert val_task(told).reward == "cte" and val_task(told).track_seeds == (1000, 1001, 1002, 1003)
    with pytest.raises(learn.ConfigError, match="unknown reward 'cte2'"):
        learn.make_config("ddqn", selection={"reward": "cte2"})
    assert learn.make_config("ddqn").selection_rule() == "4 episode(s) of 1200 steps on road/val, reward cte, every 20,000 steps"
    from drivelab.learn.base import Selection

    each, spaced = Selection(), Selection(every=1_000)  # the cadence every selecting loop asks
    assert each.due(10, 0, final=False) and not each.due(10, 0, False, default_every=500)
    assert not spaced.due(1_500, 600, final=False) and spaced.due(1_600, 600, final=False)
    assert spaced.due(1_500, 600, final=True)  # the run's end always selects
    # the learners that select by their own rule say it, so the study report states every learner's
    assert learn.make_config("bc", data=["d"], loss="mse", val_drives=[3, 5]).selection_rule() == (
        "the epoch with the lowest validation MSE on drives 3, 5 (stopping after 3 epochs without a better one)")
    assert "fewest interventions per lap on seed002-val" in learn.make_config("dagger", init="x").selection_rule()
    assert learn.make_config("dagger", init="x", keep_best=False).selection_rule().startswith("the last iteration")
    assert learn.make_config("agbc", data=["d"], fitness="accuracy").selection_rule().startswith(
        "genomes by their proxy validation accuracy on 20% of the drives")
    assert all(learn.make_config(m, **need).selection_rule() for m, need in (
        ("es", {"preset": "rays", "budget_steps": 1}), ("neat", {}), ("bc", {"data": ["d"]})))


def test_bc_through_python_and_cli_is_the_same_run(tmp_path):
    from drivelab.data.record import record
    from drivelab.drivers import PurePursuit

    rec = tmp_path / "rec"
    record(PurePursuit("continuous"), rec, style="circuit", laps=2, camera_shape=(80, 160), max_steps=40, seed=2)
    kw = dict(data=[str(rec)], epochs=2, cameras=["center"], eval_suites=[], threads=1)  # sums not on the load
    api = learn.run(learn.make_config("bc", cache_dir=str(tmp_path / "c1"), **kw), tmp_path / "api")
    proc = cli("train", "bc", "--data", str(rec), "--epochs", "2", "--cameras", "center", "--eval-suite", "",
               "--threads", "1", "--set", f"cache_dir={tmp_path / 'c2'}", "--out", str(tmp_path / "cli"), "--json")
    assert run_files(tmp_path / "api") == run_files(tmp_path / "cli")
    assert strip(api.result) == strip(json.loads(proc.stdout))


def test_simulator_imports_without_gymnasium_or_torch():
    blocker = (
        "import sys\n"
        "class Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] in ('torch', 'gymnasium'):\n"
        "            raise ImportError(f'{name} is blocked')\n"
        "sys.meta_path.insert(0, Block())\n"
        "import drivelab.sim\n"
        "from drivelab.sim.world import World\n"
        "w = World(2)\n"
        "w.reset([0, 1], [('road', 0), ('circuit', 1)])\n"
        "w.step([0.0, 0.1], [0.5, 0.5])\n"
        "assert 'torch' not in sys.modules and 'gymnasium' not in sys.modules\n"
        "print('ok')\n")
    proc = subprocess.run([sys.executable, "-c", blocker], capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr


def test_device_setting_resolves_and_refuses_clearly():
    from drivelab.models import resolve_device

    assert resolve_device("cpu").type == "cpu"
    assert resolve_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    with pytest.raises(ValueError, match="expected one of auto, cpu, cuda"):
        resolve_device("tpu")
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="sees no CUDA device"):
            resolve_device("cuda")
    with pytest.raises(learn.ConfigError, match="device"):
        learn.make_config("es", preset="rays", device="gpu")


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device (torch.cuda.is_available() is False)")
def test_cuda_gives_the_cpu_numbers():
    from drivelab.parallel import BatchedPolicy, RolloutTask, rollout

    config = learn.make_config("es", preset="rays", budget_steps=1)
    spec = config.policy.spec()
    task = RolloutTask("road", (0, 1), (0, 1), 200)
    results = {}
    for device in ("cpu", "cuda"):
        policy = BatchedPolicy(spec, device)
        thetas = np.stack([policy.flat.initial(s) for s in range(8)])
        results[device] = rollout(policy, thetas, task, chunk=4)
    assert np.allclose(results["cpu"].fitness, results["cuda"].fitness, rtol=1e-3, atol=1e-2)
    drv = spec.driver(thetas[0]).to("cuda")
    obs = {"rays": np.full((3, 12), 0.2, np.float32), "proprio": np.zeros((3, 4), np.float32)}
    assert np.allclose(drv.act(obs), spec.driver(thetas[0]).act(obs), atol=1e-5)


def test_driver_fingerprint_names_the_weights_not_the_file(tmp_path):
    from drivelab.drivers.saved import driver_fingerprint, load_driver, save_driver
    from drivelab.parallel.genome import FlatParams

    spec = learn.make_config("es", preset="rays", budget_steps=1).policy.spec()
    theta = FlatParams(spec.model).initial(0)
    drv = spec.driver(theta)
    save_driver(drv, tmp_path / "a.pt")
    save_driver(drv, tmp_path / "b.pt")
    assert (tmp_path / "a.pt").read_bytes() != (tmp_path / "b.pt").read_bytes()  # torch.save's fresh ids
    assert driver_fingerprint(load_driver(tmp_path / "a.pt")) == driver_fingerprint(drv)
    other = spec.driver(theta * 1.001)
    assert driver_fingerprint(other) != driver_fingerprint(drv)


@pytest.mark.slow  # a minute of evaluation and videos
def test_a_run_cut_off_in_its_evaluation_resumes_without_driving_it_again(tmp_path, monkeypatch):
    import drivelab.eval.evaluate as evaluation

    config = learn.make_config("es", preset="rays", budget_steps=2_000, pop=8, episode_steps=100, selection={"steps": 100, "episodes": 2},
                               seed=1, eval_suites=["seed001"], eval_videos=True)
    whole = learn.run(config, tmp_path / "run")
    report = tmp_path / "run" / "eval" / "seed001"
    assert json.loads((report / "results.json").read_text())["driver_fingerprint"]
    # cut off after results.json, before result.json and one of the videos
    (tmp_path / "run" / "result.json").unlink()
    (report / "worst_episode.mp4").unlink()
    calls = []
    real = evaluation.evaluate
    monkeypatch.setattr(evaluation, "evaluate", lambda *a, **k: calls.append(1) or real(*a, **k))
    resumed = learn.run(config, tmp_path / "run", resume=True)
    assert calls == [] and (report / "worst_episode.mp4").is_file()
    assert strip(resumed.result) == strip(whole.result)
    # a report of another driver (or suite version, or seed) is driven again and rewritten
    (tmp_path / "run" / "result.json").unlink()
    data = json.loads((report / "results.json").read_text())
    (report / "results.json").write_text(json.dumps({**data, "driver_fingerprint": "0" * 64}))
    again = learn.run(config, tmp_path / "run", resume=True)
    assert calls == [1] and strip(again.result) == strip(whole.result)
    assert json.loads((report / "results.json").read_text())["driver_fingerprint"] == data["driver_fingerprint"]


def test_the_threads_setting_holds_while_training_and_is_given_back(tmp_path, monkeypatch):
    # torch's sums depend on its thread count: a run that names one must train and evaluate
    # on it whatever an earlier run left, and leave the caller's count as it was
    import drivelab.eval.evaluate as evaluation
    from drivelab import sim

    seen = []
    method = learn.METHODS["es"]
    real = method.train
    monkeypatch.setattr(type(method), "train", lambda self, *a, **k: seen.append(
        (torch.get_num_threads(), sim.fixed_num_threads())) or real(*a, **k))
    real_evaluate = evaluation.evaluate
    monkeypatch.setattr(evaluation, "evaluate", lambda *a, **k: seen.append(
        (torch.get_num_threads(), sim.fixed_num_threads())) or real_evaluate(*a, **k))
    torch.set_num_threads(2)
    before = torch.get_num_threads()
    config = learn.make_config("es", preset="rays", budget_steps=400, pop=4, episode_steps=50, selection={"steps": 50, "episodes": 1},
                               eval_suites=["road/test"], eval_pictures=False, threads=1)
    result = learn.run(config, tmp_path / "run").result
    assert seen == [(1, 1), (1, 1)]  # the training, then the evaluation
    assert result["torch_threads"] == 1  # and the result says which count it trained on
    assert torch.get_num_threads() == before and sim.fixed_num_threads() is None


def test_checkpoints_are_compressed_where_asked_and_both_kinds_load(tmp_path):
    frames = np.zeros((1000, 80, 80, 3), np.uint8)  # a replay ring of rendered frames: mostly flat colour
    frames[:, 40:] = 90
    run_dir = RunDir(tmp_path / "run")
    run_dir.save_checkpoint({"step": 7, "frames": frames}, compress=True)
    assert run_dir.checkpoint_path.stat().st_size < frames.nbytes / 20
    ck = run_dir.load_checkpoint()
    assert ck["step"] == 7 and np.array_equal(ck["frames"], frames)
    run_dir.save_checkpoint({"step": 3})  # the other learners' states barely shrink: a plain pickle
    assert pickle.loads(run_dir.checkpoint_path.read_bytes()) == run_dir.load_checkpoint() == {"step": 3}
    run_dir.checkpoint_path.write_bytes(b"\x78" + b"torn")  # a file cut short or overwritten
    with pytest.raises(learn.RunDirError, match=r"last\.pkl: unreadable checkpoint"):
        run_dir.load_checkpoint()


@pytest.mark.parametrize("method", sorted(learn.METHODS))
def test_a_checkpoint_of_another_method_is_refused_for_every_method(method, tmp_path):
    """The run lifecycle stamps each checkpoint with its learner and refuses another's."""
    from drivelab.learn.rundir import RunDirError

    other = "neat" if method != "neat" else "es"
    RunDir(tmp_path, method=other).save_checkpoint({"generation": 3})
    with pytest.raises(RunDirError, match=f"a {other} checkpoint, not {method}"):
        RunDir(tmp_path, method=method).load_checkpoint()
    assert RunDir(tmp_path, method=other).load_checkpoint()["generation"] == 3
    RunDir(tmp_path).save_checkpoint({"generation": 1})  # a checkpoint from before the stamp is read
    assert RunDir(tmp_path, method=method).load_checkpoint()["generation"] == 1


def test_the_registry_says_what_each_method_offers_the_cli():
    from drivelab.learn.presets import SWEEPS

    for name, entry in learn.METHODS.items():
        assert entry.own_config_file == hasattr(entry.load(), "write_config"), name
        for preset in entry.presets:  # every preset of presets.py makes a valid config for its method
            config = learn.make_config(name, preset, budget_minutes=1.0)
            assert config.preset_name() == preset
        assert not entry.presets or learn.make_config(name, budget_minutes=1.0).preset_name() == entry.presets[0]
    for (preset, name), sweeps in SWEEPS.items():
        for key in sweeps:
            for value in learn.METHODS[name].default_sweep(preset, key):
                learn.METHODS[name].config.model_validate(  # each default value is a valid setting
                    {**learn.make_config(name, preset, budget_minutes=1.0, **({"init": "x"} if name == "dagger" else {})
                                         ).model_dump(), key: value})
    assert learn.METHODS["ddqn"].presets == ("seed001", "rays") and learn.METHODS["es"].presets == ("rays", "seed001")
    with pytest.raises(ValueError, match="give them"):
        learn.METHODS["bc"].default_sweep(None, "lr")
    with pytest.raises(learn.ConfigError, match="bc has no presets"):
        learn.make_config("bc", "rays", data=["x"])


@pytest.mark.parametrize("method", list(learn.METHODS))
def test_every_flag_of_a_method_is_a_cli_option_that_sets_its_field(method):
    """The CLI's options are the config's flagged fields: each one's help is the field's
    description, and giving it lands at the field's path."""
    from drivelab.cli.train import _option_value, _overrides
    from drivelab.learn.settings import flags

    entry = learn.METHODS[method]
    found = flags(entry.config)
    assert {"seed", "eval-suite", "budget-minutes", "device", "threads", "eval-videos"} <= set(found)
    result = cli("train", method, "--help")
    help_text = " ".join(result.stdout.split())
    for name, flag in found.items():
        assert f"--{name}" in result.stdout, name
        assert flag.help.split(":")[0].split()[0] in help_text, name
        head, *rest = flag.path.split(".")
        assert head in entry.config.model_fields, flag.path
    tree = _overrides({"eval_suite": found["eval-suite"]}, {"eval_suite": "road/test,seed001"}, [])
    assert tree == {"eval_suites": ["road/test", "seed001"]}
    if "memory" in found:
        assert _option_value(found["memory"], "2,4") == [2, 4]


def test_settings_say_their_flags_and_what_a_resume_may_change():
    from drivelab.learn.settings import flags, resumable

    assert flags(learn.METHODS["ga"].config)["truncation"].path == "ga.truncation"  # a section's field
    assert flags(learn.METHODS["es"].config)["lr"].path == "es.lr"
    assert "sigma" in flags(learn.METHODS["rs"].config)  # redeclared with its own default: still a flag
    assert "eval-suite" in flags(learn.METHODS["bc"].config)
    assert "cte" in flags(learn.METHODS["ddqn"].config)["reward"].help  # the registry's names in the help
    assert {"budget_minutes", "eval_suites", "threads", "generations"} <= resumable(learn.METHODS["neat"].config)
    assert "pop" not in resumable(learn.METHODS["neat"].config)
    with pytest.raises(learn.ConfigError, match="unknown reward 'eq3'; expected one of cte, cte_delta"):
        learn.make_config("ddqn", reward="eq3")
    with pytest.raises(learn.ConfigError, match="selection.reward: .*unknown reward 'eq3'"):
        learn.make_config("es", selection={"reward": "eq3"})
    with pytest.raises(learn.ConfigError, match="unknown style 'moon'; expected one of road, circuit, ninety"):
        learn.make_config("neat", style="moon")
    with pytest.raises(learn.ConfigError, match="unknown backend 'gpu'; expected one of local, pool, ray"):
        learn.make_config("agbc", backend="gpu")


def test_a_fields_choices_come_from_its_registry_or_literal_even_inside_an_optional():
    from drivelab.envs.rewards import REWARDS
    from drivelab.learn.base import Selection
    from drivelab.learn.settings import choices

    config = learn.METHODS["es"].config
    assert choices(config.model_fields["backend"]) == ("local", "pool", "ray")
    assert choices(Selection.model_fields["reward"]) == tuple(REWARDS)  # RewardName | None
    assert choices(learn.METHODS["bc"].config.model_fields["loss"]) == ("mae", "mse")
    assert choices(config.model_fields["seed"]) == ()


def test_the_run_lifecycle_resumes_from_the_checkpoint_and_counts_time_across_resumes(tmp_path):
    from drivelab.learn.base import Budget, begin

    config = learn.make_config("es", preset="rays", budget_steps=100)
    run_dir = RunDir(tmp_path / "run", method="es")
    assert begin(run_dir, config, resume=False, covers=None) is None and (tmp_path / "run" / "config.yaml").is_file()
    for g in (1, 2, 3):
        run_dir.log({"generation": g})
    run_dir.save_checkpoint({"generation": 2, "elapsed": 90.0})
    ck = begin(run_dir, config, resume=True, covers=lambda row, ck: row["generation"] <= ck["generation"])
    assert ck["generation"] == 2 and [r["generation"] for r in run_dir.metrics()] == [1, 2]  # row 3 came after it
    with pytest.raises(learn.RunDirError, match="a es checkpoint, not bc"):
        begin(RunDir(tmp_path / "run", method="bc"), config, resume=True, covers=lambda row, ck: True)
    budget = Budget(minutes=2, elapsed=ck["elapsed"])
    assert not budget.spent()
    budget.lap()
    budget.elapsed += 40  # as if 40 s of this unit had passed: the unit under way counts
    assert budget.spent() and budget.stop() < 1 and Budget(None, 1e9).spent() is False and Budget(None, steps=10).spent(10)


def test_every_method_names_its_model_one_way():
    from drivelab.cli.train import _overrides
    from drivelab.learn.base import validate
    from drivelab.learn.settings import flags

    bc = learn.make_config("bc", data=["d"], model={"name": "resnet", "depth": 32})
    assert bc.model_spec() == {"name": "resnet", "input_shape": [66, 200], "channels": 3, "outputs": 1, "depth": 32}
    assert learn.make_config("bc", data=["d"]).model.name == "pilotnet"  # a bare name, the default
    es = learn.make_config("es", preset="rays", budget_steps=1, policy={"model": {"name": "mlp", "sizes": [16, 8, 1]}})
    ddqn = learn.make_config("ddqn", preset="rays")
    assert es.policy.model.kwargs == {"sizes": [16, 8, 1]} and ddqn.model.name == "mlp"
    # a run folder from before: model NAME and model_kwargs
    old = validate(learn.METHODS["bc"].config, {"method": "bc", "data": ["d"], "model": "agbc",
                                                "model_kwargs": {"genome": "S64-Pmax"}}, "config.yaml")
    assert old.model.model_dump() == {"name": "agbc", "genome": "S64-Pmax"} and "model_kwargs" not in old.model_dump()
    # the CLI: --model names it, --set model.KEY=V gives its arguments
    found = {f.name.replace("-", "_"): f for f in flags(learn.METHODS["bc"].config).values()}
    tree = _overrides(found, {"model": "agbc"}, ["model.genome=S64-Pmax-S128"])
    assert learn.make_config("bc", data=["d"], **tree).model_spec()["genome"] == "S64-Pmax-S128"


def test_a_run_folder_from_before_the_selection_rule_reads_as_the_rule_it_ran_with():
    from drivelab.learn.base import validate

    old = {"method": "ddqn", "preset": "seed001", "reward": "cte_delta", "budget_steps": 300_000,
           "model": {"name": "atari_cnn", "input_shape": [80, 80], "outputs": 15},
           "eval_every": 20_000, "val_episodes": 4, "val_steps": 1200}
    config = validate(learn.METHODS["ddqn"].config, old, "config.yaml")
    # those runs kept the network that validated best with Eq. 1, whatever their training reward
    assert config.selection_rule() == "4 episode(s) of 1200 steps on road/val, reward cte, every 20,000 steps"
    es = validate(learn.METHODS["es"].config, {**learn.make_config("es", preset="seed001").model_dump(
        exclude={"selection"}), "val_episodes": 2, "val_steps": 600}, "config.yaml")
    assert (es.selection.episodes, es.selection.steps, es.selection.reward) == (2, 600, "cte")


def test_a_runs_evaluation_keeps_its_drive_in_flight_in_the_suites_folder(tmp_path, monkeypatch):
    """finish() gives each suite's evaluation eval/<suite>/in_flight.pkl as its checkpoint
    (an unreadable one there is ignored, then replaced and removed with the drive done)."""
    import drivelab.eval.evaluate as evaluation
    from drivelab.drivers.saved import load_driver
    from drivelab.learn.base import finish

    folder = tmp_path / "run" / "eval" / "road_val"
    folder.mkdir(parents=True)
    (folder / "in_flight.pkl").write_bytes(b"cut mid-write")
    given = []
    real = evaluation.evaluate
    monkeypatch.setattr(evaluation, "evaluate", lambda *a, **k: given.append(k.get("checkpoint")) or real(*a, **k))
    out = finish(RunDir(tmp_path / "run"), load_driver("expert"), ["road/val"], pictures=False)
    assert given == [folder / "in_flight.pkl"] and not given[0].exists()
    assert out["road/val"]["summary"]["crash_rate"] == 0.0  # the expert stayed on every road
