
import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import drivelab
from drivelab.drivers import PurePursuit
from drivelab.envs import ENV_IDS
from drivelab.envs.drive import DriveEnv, DriveVectorEnv
from drivelab.envs.rewards import REWARDS, RewardInputs

gym.register_envs(drivelab)

OBS_MODES = ["camera", "rays", "proprio", "state", ["camera", "rays", "proprio"]]
ACTION_MODES = ["continuous", "steer", "discrete", "neat"]


@pytest.mark.parametrize("env_id", list(ENV_IDS.values()))
@pytest.mark.parametrize("obs_mode", OBS_MODES, ids=str)
@pytest.mark.parametrize("action_mode", ACTION_MODES)
def test_check_env(env_id, obs_mode, action_mode):
    env = gym.make(env_id, obs_mode=obs_mode, action_mode=action_mode, camera_shape=(32, 40),
                   render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    obs, _ = env.reset(seed=1)
    assert env.observation_space.contains(obs)


def test_spaces_match_the_contract():
    env = gym.make("drivelab/Road-v0", obs_mode=["camera", "rays", "proprio", "state"],
                   cameras=("left", "center", "right"), camera_shape=(66, 200))
    space = env.observation_space
    assert set(space.spaces) == {"camera_left", "camera_center", "camera_right", "rays", "proprio", "state"}
    assert space["camera_center"].shape == (66, 200, 3) and space["camera_center"].dtype == np.uint8
    assert space["rays"].shape == (12,) and space["proprio"].shape == (4,) and space["state"].shape == (6,)
    assert gym.make("drivelab/Road-v0", action_mode="discrete").action_space.n == 15
    assert gym.make("drivelab/Road-v0", action_mode="neat").action_space.shape == (4,)
    assert gym.make("drivelab/Road-v0").spec.max_episode_steps == 1200


def test_make_vec_gives_the_native_vector_env():
    venv = gym.make_vec("drivelab/Circuit-v0", num_envs=16, vectorization_mode="vector_entry_point",
                        obs_mode="rays")
    assert isinstance(venv.unwrapped, DriveVectorEnv)
    obs, info = venv.reset(seed=0)
    assert obs.shape == (16, 12) and obs.dtype == np.float32
    obs2, rew, term, trunc, info = venv.step(venv.action_space.sample())
    assert rew.shape == (16,) and term.dtype == bool and info["cte"].shape == (16,)
    assert venv.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    assert venv.unwrapped.core.max_episode_steps == 1200


def _rollout_single(env_id, seed, steps, **kw):
    env = gym.make(env_id, **kw)
    drv = PurePursuit(kw.get("action_mode", "continuous"))
    obs, info = env.reset(seed=seed)
    out = [(obs, info)]
    for k in range(steps):
        a = drv.act(None, env.unwrapped.privileged())[0]
        if k % 7 == 0:
            a = env.action_space.sample() * 0 + a  # same type, unchanged
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, info, r, term, trunc))
        if term or trunc:
            obs, info = env.reset()
            out.append((obs, info))
    return out


def test_determinism_single_env_1000_steps():
    kw = dict(obs_mode=["camera", "rays", "state"], camera_shape=(24, 32), termination="terminate",
              domain_randomization=True)
    a = _rollout_single("drivelab/Circuit-v0", 5, 1000, **kw)
    b = _rollout_single("drivelab/Circuit-v0", 5, 1000, **kw)
    assert len(a) == len(b)
    for x, y in zip(a, b):
        for k in x[0]:
            assert np.array_equal(x[0][k], y[0][k])
        assert x[1] == y[1]
        assert x[2:] == y[2:]


def test_determinism_vector_env_1000_steps():
    def run():
        venv = DriveVectorEnv(6, style="ninety", obs_mode=["camera", "rays"], camera_shape=(16, 16),
                              action_mode="neat")
        venv.reset(seed=11)
        rng = np.random.default_rng(0)
        hist = []
        for _ in range(1000):
            obs, r, te, tr, info = venv.step(rng.random((6, 4)).astype(np.float32))
            hist.append((obs["camera"].copy(), obs["rays"].copy(), r.copy(), te.copy(), info["progress"].copy()))
        return hist

    for x, y in zip(run(), run()):
        for u, v in zip(x, y):
            assert np.array_equal(u, v)


def test_car_i_of_the_vector_env_is_a_single_env_seeded_seed_plus_i():
    """Random actions so episodes end and the NEXT_STEP autoreset is exercised too."""
    n, seed, steps = 3, 40, 400
    kw = dict(style="road", obs_mode=["rays", "state"], termination="terminate", max_episode_steps=150)
    venv = DriveVectorEnv(n, **kw)
    rng = np.random.default_rng(3)
    actions = rng.uniform(-0.4, 1.0, size=(steps, n, 2)).astype(np.float32)
    vobs, _ = venv.reset(seed=seed)
    vhist = [vobs["rays"].copy()]
    for t in range(steps):
        vobs, r, te, tr, info = venv.step(actions[t])
        vhist.append(vobs["rays"].copy())
    resets = 0
    for i in range(n):
        env = DriveEnv(**kw)
        obs, _ = env.reset(seed=seed + i)
        assert np.array_equal(obs["rays"], vhist[0][i])
        done = False
        for t in range(steps):
            if done:
                obs, _ = env.reset()  # the vector env resets on this step, ignoring the action
                resets += 1
                done = False
            else:
                obs, r, te, tr, _ = env.step(actions[t, i])
                done = te or tr
            assert np.array_equal(obs["rays"], vhist[t + 1][i]), (i, t)
    assert resets > 0


def test_intervene_puts_the_car_back_and_counts_once():
    env = DriveVectorEnv(1, style="circuit", obs_mode="state", action_mode="steer", termination="intervene",
                         tracks=[2001])
    env.reset(seed=0)
    events = 0
    for _ in range(400):  # full right lock: it leaves the road again and again
        obs, r, te, tr, info = env.step(np.ones((1, 1), np.float32))
        if info["off_track"][0]:
            events += 1
            st = env.core.world.state
            from drivelab.sim import world as W

            assert abs(st[W.CTE, 0]) < 0.01 and abs(st[W.HEADING_ERROR, 0]) < 0.01
            assert st[W.SPEED, 0] <= 8.0 + 1e-9
        assert not te[0]
    assert events >= 2
    assert info["interventions"][0] == events


def test_road_end_is_a_success():
    env = DriveVectorEnv(1, style="road", obs_mode="state", tracks=[3])
    drv = PurePursuit()
    obs, _ = env.reset(seed=0)
    for _ in range(4000):
        obs, r, te, tr, info = env.step(drv.act(obs, env.privileged()))
        if te[0]:
            break
    assert te[0] and info["finished"][0] and info["interventions"][0] == 0
    assert info["progress"][0] >= 1000.0 - 1


@pytest.mark.parametrize("kw, match", [
    (dict(obs_mode="lidar"), "unknown obs_mode 'lidar'"),
    (dict(action_mode="fly"), "unknown action_mode 'fly'"),
    (dict(reward="fun"), "unknown reward 'fun'"),
    (dict(termination="never"), "unknown termination 'never'"),
    (dict(cameras=("top",)), "unknown camera 'top'"),
    (dict(tracks="circuit/val"), "circuit tracks but this env drives style 'road'"),
    (dict(tracks="road/holdout"), "unknown split 'holdout'"),
    (dict(camera_shape=(0, 80)), r"camera_shape\[0\] \(H\) must be a whole number in \[8, 4096\], got 0"),
    (dict(camera_shape=(80, 100000)), r"camera_shape\[1\] \(W\) must be a whole number in \[8, 4096\]"),
    (dict(camera_shape=(80.5, 80)), r"camera_shape\[0\] \(H\)"),
    (dict(camera_shape=80), r"camera_shape must be \(H, W\), got 80"),
    (dict(n_rays=0), "n_rays must be a whole number >= 1, got 0"),
    (dict(ray_range=0.0), "ray_range must be a finite number > 0, got 0.0"),
    (dict(target_speed=float("nan")), "target_speed must be a finite number >= 0, got nan"),
    (dict(target_speed=-1.0), "target_speed must be a finite number >= 0"),
    (dict(max_cte=0), "max_cte must be a finite number > 0, got 0"),
    (dict(cte_limit=float("inf")), "cte_limit must be a finite number > 0, got inf"),
])
def test_bad_arguments_are_clear_errors(kw, match):
    with pytest.raises(ValueError, match=match):
        DriveEnv(style="road", **kw)


def test_bad_vector_sizes_reset_options_and_a_closed_env_are_clear_errors():
    with pytest.raises(ValueError, match="num_envs \\(cars\\) must be a whole number >= 1, got 0"):
        DriveVectorEnv(0, style="road", obs_mode="rays")
    env = DriveEnv(style="road", obs_mode="rays")
    with pytest.raises(ValueError, match="unknown reset option 'trak_seed'; expected some of track_seed, "
                                         "start_offset, start_heading"):
        env.reset(seed=0, options={"trak_seed": 7})
    with pytest.raises(ValueError, match=r"options\['start_heading'\]: expected one finite number"):
        env.reset(seed=0, options={"start_heading": "left"})
    with pytest.raises(ValueError, match=r"options\['start_offset'\] = 40 m puts car 0 off its track"):
        env.reset(seed=0, options={"start_offset": 40.0})
    _, info = env.reset(seed=0, options={"start_offset": 1.0})
    assert abs(info["cte"]) < 5  # never the internal 10000 of a car outside its track
    env.close()
    for call in (lambda: env.reset(seed=0), lambda: env.step(np.zeros(2, np.float32))):
        with pytest.raises(RuntimeError, match="closed DriveEnv"):
            call()


def test_unknown_style_is_a_clear_error():
    with pytest.raises(ValueError, match="unknown style 'moon'"):
        DriveVectorEnv(2, style="moon")


def test_nan_action_names_the_car():
    env = DriveVectorEnv(4, style="road", obs_mode="rays")
    env.reset(seed=0)
    a = np.zeros((4, 2), np.float32)
    a[2, 0] = np.nan
    with pytest.raises(ValueError, match="car 2"):
        env.step(a)
    d = DriveVectorEnv(2, style="road", obs_mode="rays", action_mode="discrete")
    d.reset(seed=0)
    with pytest.raises(ValueError, match="car 1 is 15"):
        d.step(np.array([3, 15]))


def test_out_of_range_actions_are_clipped_and_counted():
    env = DriveEnv(style="road", obs_mode="rays")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([3.0, 0.5], np.float32))
    assert info["clipped"] == 1
    _, _, _, _, info = env.step(np.array([-3.0, 2.0], np.float32))
    assert info["clipped"] == 3


def test_observations_are_fresh_arrays():
    env = DriveEnv(style="road", obs_mode=["camera", "rays"], camera_shape=(16, 16))
    o1, _ = env.reset(seed=0)
    o2, *_ = env.step(np.array([0.0, 1.0], np.float32))
    o3, *_ = env.step(np.array([0.5, 1.0], np.float32))
    assert not np.shares_memory(o2["rays"], o3["rays"]) and not np.shares_memory(o2["camera"], o3["camera"])


def test_track_seed_option_pins_the_track():
    env = DriveEnv(style="circuit", obs_mode="rays")
    _, info = env.reset(seed=0, options={"track_seed": 1234})
    assert info["track_seed"] == 1234 and info["laps"] == 0
    _, info = env.reset(seed=0)
    assert 0 <= info["track_seed"] < 1000
    assert DriveEnv(style="road", obs_mode="rays").reset(seed=0)[1]["laps"] is None


def test_render_shows_camera_and_map_with_the_trajectory():
    env = gym.make("drivelab/Circuit-v0", obs_mode="rays", render_mode="rgb_array", termination="intervene")
    env.reset(seed=0)
    first = env.render()
    drv = PurePursuit()
    for _ in range(100):
        env.step(drv.act(None, env.unwrapped.privileged())[0])
    frame = env.render()
    assert frame.shape == (240, 560, 3) and frame.dtype == np.uint8
    from drivelab.sim.topdown import TRAIL

    trail = np.all(frame[:, 320:] == TRAIL, axis=-1).sum()
    assert trail > 20 and trail > np.all(first[:, 320:] == TRAIL, axis=-1).sum()


def _inputs(**kw):
    n = 3
    base = dict(cte=np.array([0.0, 0.875, -2.0]), prev_cte=np.array([0.5, 0.5, -2.0]), max_cte=1.75,
                speed=np.full(n, 8.0), heading_error=np.zeros(n), progress_delta=np.array([0.4, 0.4, 0.0]),
                checkpoints=np.array([0.0, 1.0, 0.0]), off_road=np.array([False, False, True]),
                collision=np.zeros(n, bool), edge_dist=np.array([3.5, 2.6, -0.1]), half_width=np.full(n, 3.5),
                steer_delta=np.array([0.0, 0.1, 0.0]))
    base.update(kw)
    return RewardInputs(**base)


def test_rewards_closed_forms():
    r = _inputs()
    assert REWARDS["cte"](r) == pytest.approx([1.0, 0.5, 0.0])
    assert REWARDS["cte_delta"](r) == pytest.approx([0.5, -0.375, 0.0])
    assert REWARDS["donkey"](r) == pytest.approx([8.0, 4.0, -1.0])
    assert REWARDS["donkey"](_inputs(collision=np.array([True, False, False])))[0] == -2.0
    assert REWARDS["checkpoints"](r) == pytest.approx([0.04, 1.04, -1.0])
    assert REWARDS["safe"](r) == pytest.approx([0.04 + 0.05, 1.04 + 0.05 * 2.6 / 3.5 - 0.005, -1.0])


def test_results_do_not_depend_on_the_thread_count():
    from drivelab.sim import set_num_threads
    import numba

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba sees one core here (NUMBA_NUM_THREADS=1): 1 and 2 threads cannot be compared")

    def run():
        venv = DriveVectorEnv(8, style="circuit", obs_mode=["camera", "rays"], camera_shape=(24, 24))
        venv.reset(seed=3)
        drv = PurePursuit()
        obs = None
        for _ in range(200):
            obs, *_ = venv.step(drv.act(obs, venv.privileged()))
        return obs

    try:
        set_num_threads(1)
        one = run()
        set_num_threads(numba.config.NUMBA_NUM_THREADS)
        many = run()
        assert numba.get_num_threads() == numba.config.NUMBA_NUM_THREADS  # the setting held
    finally:
        set_num_threads(None)  # back to automatic
    assert np.array_equal(one["camera"], many["camera"]) and np.array_equal(one["rays"], many["rays"])


def test_automatic_threads_leave_busy_cores_alone(monkeypatch):
    import numba

    from drivelab import sim

    limit = numba.config.NUMBA_NUM_THREADS
    sim.set_num_threads(None)
    monkeypatch.setattr(sim, "_busy_elsewhere", lambda: float(limit + 3))  # a loaded machine
    monkeypatch.setitem(sim._state, "checked", -1e9)
    monkeypatch.setitem(sim._state, "busy", [])
    assert sim.auto_threads() == 1
    monkeypatch.setattr(sim, "_busy_elsewhere", lambda: 0.0)  # quiet again: all cores, once counted
    monkeypatch.setitem(sim._state, "busy", [])
    monkeypatch.setitem(sim._state, "checked", -1e9)
    assert sim.auto_threads() == limit
    sim.set_num_threads(1)
    assert sim.auto_threads() == 1  # a fixed setting wins
    sim.set_num_threads(None)


def test_a_wrong_shape_action_names_the_action_space():
    env = DriveVectorEnv(2, style="road", obs_mode="rays", action_mode="continuous")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action_mode 'continuous' takes Box\(shape=\(2,\)\) per car"):
        env.step(np.zeros((2, 3), np.float32))
    disc = DriveVectorEnv(2, style="road", obs_mode="rays", action_mode="discrete")
    disc.reset(seed=0)
    with pytest.raises(ValueError, match=r"takes Discrete\(15\) per car"):
        disc.step(np.zeros(3, np.int64))


ASYNC_CHECK = """
import multiprocessing, numpy as np, gymnasium as gym, drivelab
assert multiprocessing.get_start_method() == "fork"
parent = gym.make("drivelab/Circuit-v0", obs_mode="rays")  # kernels run here first: the pool exists before the fork
parent.reset(seed=0)
for _ in range(5):
    parent.step(parent.action_space.sample())
kw = dict(num_envs=2, obs_mode="rays", action_mode="steer", max_episode_steps=30)
runs = []
for mode in ("async", "sync"):
    env = gym.make_vec("drivelab/Circuit-v0", vectorization_mode=mode, **kw)
    obs, _ = env.reset(seed=7)
    seen = [obs]
    for k in range(40):  # through one truncation and its autoreset
        obs, *_ = env.step(np.full((2, 1), 0.3 * np.sin(k / 5), dtype=np.float32))
        seen.append(obs)
    env.close()
    runs.append(np.stack(seen))
assert np.array_equal(runs[0], runs[1])
print("same")
"""


def test_gymnasiums_async_vector_env_forks_after_drivelab_ran():
    """GNU OpenMP aborts a forked child that starts a parallel region after its parent
    did: forked workers run the one-thread kernels, and give the sync env's numbers."""
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", ASYNC_CHECK], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0 and proc.stdout.strip() == "same", proc.stderr[-2000:]


def test_the_state_and_event_rows_are_read_by_name():
    from drivelab.sim import world as W

    assert [getattr(W, n.upper()) for n in W.STATE_NAMES] == list(range(W.NSTATE))
    assert [getattr(W, "E_" + n.upper()) for n in W.EVENT_NAMES] == list(range(W.NEVENT))
    world = W.World(2)
    world.reset([0, 1], [("road", 0), ("road", 1)])
    for _ in range(30):
        world.step([0.0, 0.3], [0.5, 0.5])
    assert np.shares_memory(world.car.cte, world.state)  # a view: it follows the World as it steps
    assert np.array_equal(world.car.steps, world.state[W.STEPS]) and world.car.steps[0] == 30
    assert np.array_equal(world.event.off_road, world.events[W.E_OFF_ROAD])
