"""Double DQN: the target, the replay ring, the loop through the learner interface."""

import json

import numpy as np
import pytest
import torch

from drivelab import learn
from drivelab.drivers.saved import driver_fingerprint, load_driver
from drivelab.learn import RunDir
from drivelab.learn.ddqn import Replay, adam, double_dqn_targets, restore_adam
from tests.conftest import cli, without_timings

TINY = dict(budget_steps=1_600, selection={"every": 800, "episodes": 2, "steps": 100}, episode_steps=150,
            learning_starts=200, eps_steps=800, checkpoint_every=800, eval_suites=["seed001"], seed=5,
            eval_pictures=False)


def test_double_dqn_target_uses_the_online_argmax_and_the_target_value():
    q = torch.nn.Linear(2, 3, bias=False)
    t = torch.nn.Linear(2, 3, bias=False)
    with torch.no_grad():
        q.weight[:] = torch.tensor([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]])  # online prefers action 0 or 1
        t.weight[:] = torch.tensor([[5.0, 0.0], [0.0, 7.0], [100.0, 100.0]])  # target would prefer action 2
    s2 = torch.tensor([[1.0, 0.0], [0.0, 1.0]])
    y = double_dqn_targets(q, t, torch.tensor([1.0, 1.0]), torch.tensor([0.0, 1.0]), s2, 0.5)
    assert torch.allclose(y, torch.tensor([1.0 + 0.5 * 5.0, 1.0]))  # not the max of the target (100)


def test_replay_stores_each_frame_once_and_never_samples_reset_steps():
    rb = Replay(40, 2, (3,), np.uint8)
    assert rb.obs.shape == (20, 2, 3)  # one frame per car and step, no separate next-frame copy
    for t in range(30):  # car 1 is reset every 5th step (that step is no transition)
        rb.add_obs(np.array([[t % 256] * 3, [t % 256] * 3], np.uint8))
        rb.add_step(np.array([t % 15, t % 15]), np.array([t, -t], np.float32), np.array([False, t % 5 == 4]),
                    np.array([True, t % 5 != 0]))
    rb.add_obs(np.array([[30] * 3, [30] * 3], np.uint8))
    s, a, r, d, s2 = rb.sample(np.random.default_rng(0), 500)
    assert np.all(s2[:, 0].astype(int) == (s[:, 0].astype(int) + 1))  # the next state is the next stored frame
    assert np.all(a == s[:, 0] % 15) and np.allclose(np.abs(r), s[:, 0])
    car1 = r < 0
    assert not np.any(s[car1, 0] % 5 == 0)  # steps that only reset car 1 never come out
    assert np.all(d[car1] == (s[car1, 0] % 5 == 4))


def test_a_restored_adam_keeps_its_kernel_and_its_params_layout():
    from drivelab.models.atari import AtariCNN

    def grads(model):
        model(torch.rand(2, 3, 80, 80)).sum().backward()

    torch.manual_seed(0)
    old = AtariCNN()  # a checkpoint made with plain Adam on channels-first weights
    plain = torch.optim.Adam(old.parameters(), lr=1e-3)
    grads(old)
    plain.step()
    net = AtariCNN().to(memory_format=torch.channels_last)
    net.load_state_dict(old.state_dict())
    opt = adam(net.parameters(), 1e-3)
    restore_adam(opt, plain.state_dict())
    assert opt.param_groups[0]["fused"] == opt.defaults["fused"]
    for p in net.parameters():
        st = opt.state[p]
        assert st["exp_avg"].stride() == st["exp_avg_sq"].stride() == p.stride()
        assert torch.equal(st["exp_avg"], plain.state[dict(zip(net.parameters(), old.parameters()))[p]]["exp_avg"])
    grads(net)
    opt.step()
    assert int(opt.state[next(net.parameters())]["step"]) == 2


def test_ddqn_runs_through_the_interface_deterministically_and_resumes(tmp_path):
    a = learn.run(learn.make_config("ddqn", preset="rays", **TINY), tmp_path / "a")
    b = learn.run(learn.make_config("ddqn", preset="rays", **TINY), tmp_path / "b")
    assert without_timings(RunDir(tmp_path / "a").metrics()) == without_timings(RunDir(tmp_path / "b").metrics())
    assert a.result["steps"] == 1_600 and a.result["eval"]["seed001"]["n_episodes"] == 20
    assert {"driver.pt", "learning_curve.png", "result.json", "config.yaml"} <= {p.name for p in (tmp_path / "a").iterdir()}
    assert (tmp_path / "a" / "checkpoints" / "last.pkl").read_bytes()[:1] == b"\x78"  # compressed: the replay shrinks
    drv = load_driver(tmp_path / "a")
    assert drv.action_mode == "discrete" and drv.obs_mode == ["rays", "proprio"]
    # resume with more budget: continues from the checkpoint (replay ring included)
    more = learn.run(learn.make_config("ddqn", preset="rays", resume_from=tmp_path / "a", budget_steps=2_400),
                     tmp_path / "a", resume=True)
    rows = RunDir(tmp_path / "a").metrics()
    assert more.result["steps"] == 2_400 and [r["steps"] for r in rows] == [800, 1600, 2400]
    assert rows[-1]["updates"] > rows[1]["updates"]


class _Stop(Exception):
    pass


def test_a_run_stopped_between_checkpoints_resumes_to_the_uninterrupted_numbers(tmp_path):
    """A long run is cut off (a session ends, a machine goes) wherever it is; its checkpoint
    keeps the env with the episodes in flight, so the resumed run is the uninterrupted one."""
    settings = dict(TINY, budget_steps=2_400, checkpoint_every=600)  # checkpoints between the selections
    whole = learn.run(learn.make_config("ddqn", preset="rays", **settings), tmp_path / "whole")

    def stop_after_1_300(step, total, text):
        if step >= 1_300:
            raise _Stop

    with pytest.raises(_Stop):
        learn.run(learn.make_config("ddqn", preset="rays", **settings), tmp_path / "cut", progress=stop_after_1_300)
    assert RunDir(tmp_path / "cut").load_checkpoint()["step"] == 1_200  # the last one before the stop
    cut = learn.run(learn.make_config("ddqn", preset="rays", resume_from=tmp_path / "cut"), tmp_path / "cut", resume=True)
    assert without_timings(RunDir(tmp_path / "cut").metrics()) == without_timings(RunDir(tmp_path / "whole").metrics())
    assert cut.result["eval"]["seed001"]["summary"] == whole.result["eval"]["seed001"]["summary"]
    assert driver_fingerprint(load_driver(tmp_path / "cut")) == driver_fingerprint(load_driver(tmp_path / "whole"))
    # each row's rate is its steps over its training time, across the resume too; elapsed_s is
    # rounded to 0.01 s, which is several per cent of a tiny run's row, so the rate is bounded by it
    rows = RunDir(tmp_path / "cut").metrics()
    for before, row in zip([{"steps": 0, "elapsed_s": 0.0}] + rows, rows):
        steps, seconds = row["steps"] - before["steps"], row["elapsed_s"] - before["elapsed_s"]
        fastest = steps / max(seconds - 0.01, 1e-9)
        slowest = steps / (seconds + 0.01)
        assert slowest - 0.05 <= row["steps_per_s"] <= fastest + 0.05, (row, before)


def test_grey_stacked_camera_frames_give_a_driver_that_stacks_the_same_way(tmp_path):
    cfg = learn.make_config("ddqn", preset="seed001", camera_shape=[40, 40],
                            model={"name": "atari_cnn", "input_shape": [40, 40], "outputs": 15}, frame_stack=4,
                            grey=True, budget_steps=240, learning_starts=50, selection={"every": 240, "episodes": 1, "steps": 30},
                            checkpoint_every=240, eval_suites=[], num_envs=4)
    res = learn.run(cfg, tmp_path / "cam")
    drv = load_driver(tmp_path / "cam")
    assert drv.grey and drv.memory == (4, 1) and drv.model_spec["channels"] == 4
    assert res.result["updates"] > 0
    frame = np.random.default_rng(0).integers(0, 255, (2, 40, 40, 3), dtype=np.uint8)
    assert drv.act(frame, None).shape == (2,)


def test_ddqn_cli_and_bad_settings(tmp_path):
    proc = cli("train", "ddqn", "--preset", "rays", "--budget-steps", "800", "--set", "selection.every=800",
               "--set", "learning_starts=100", "--set", "selection.episodes=1", "--set", "selection.steps=50",
               "--eval-suite", "", "--out", str(tmp_path / "run"), "--json")
    assert json.loads(proc.stdout)["steps"] == 800
    bad = cli("train", "ddqn", "--preset", "rays", "--budget-steps", "800", "--target-sync", "sometimes",
              "--out", str(tmp_path / "bad"), check=False)
    assert bad.returncode != 0 and "target_sync" in bad.stderr
    with pytest.raises(learn.ConfigError, match="batch_size 64 exceeds buffer_size 10"):
        learn.make_config("ddqn", preset="rays", buffer_size=10)


@pytest.mark.slow  # about 30 s on 2 quiet cores: make test-slow
def test_ddqn_learns_to_drive_held_out_roads_better_than_a_random_driver(tmp_path):
    from drivelab.eval.evaluate import evaluate
    from drivelab.eval.suites import get_suite

    config = learn.make_config("ddqn", preset="rays", budget_steps=40_000, eps_steps=20_000, seed=0,
                               selection={"every": 20_000, "episodes": 2}, eval_suites=["seed001"])
    learned = learn.run(config, tmp_path / "ddqn").result["eval"]["seed001"]["summary"]
    rand = evaluate(load_driver("random", seed=0), get_suite("seed001"), keep_trajectories=False).to_json()["summary"]
    # measured: Eval 89 against 14, 150 m against 15 m on the 20 held-out roads; the margin asked is 3x
    assert learned["eval_mean"] > 3 * rand["eval_mean"] and learned["distance_mean"] > 3 * rand["distance_mean"]


def test_a_checkpoint_also_comes_after_checkpoint_minutes_of_training(tmp_path, monkeypatch):
    """A camera run makes a few steps a second: checkpoints by steps alone would come an hour apart."""
    saved = []
    real = RunDir.save_checkpoint

    def counting(self, state, **kw):
        saved.append(state["step"])
        return real(self, state, **kw)

    monkeypatch.setattr(RunDir, "save_checkpoint", counting)
    settings = dict(preset="rays", budget_steps=160, learning_starts=50, eval_suites=[], checkpoint_every=10**6,
                    selection={"every": 160, "episodes": 1, "steps": 20})
    learn.run(learn.make_config("ddqn", **settings), tmp_path / "steps")
    assert saved == [160]  # by steps alone: only the last
    saved.clear()
    learn.run(learn.make_config("ddqn", checkpoint_minutes=1e-9, **settings), tmp_path / "minutes")
    assert len(saved) > 1 and saved[-1] == 160 and saved == sorted(saved)
    with pytest.raises(learn.ConfigError, match="checkpoint_minutes"):
        learn.make_config("ddqn", preset="rays", checkpoint_minutes=0)
