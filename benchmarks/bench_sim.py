"""Simulator throughput, reset cost, and ratios against gymnasium CarRacing-v3 measured in this run.

    python benchmarks/bench_sim.py [--quick] [--json-out FILE]

Every figure is env-steps per second including the returned observation arrays and
infos (``DriveVectorEnv.step``). The throughput table runs cars in ``intervene`` mode with
a gentle sinusoidal steering (no resets: the simulator's own speed). The RL workload
section measures what an RL user runs first: ``gym.make_vec`` / ``gym.make``, random
actions (``steer`` mode: random steering leaves the road within seconds),
``termination="terminate"`` and tracks drawn from ``road/train``, so cars reset onto
new roads all the time; it is timed from a cold and from a warm on-disk raster cache
(:mod:`drivelab.sim.cache`), each in a fresh process, against the same set-up's
no-reset throughput. Thread settings are printed.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import time

import numpy as np


def timed(fn, min_time: float, min_reps: int = 2, warmup: int = 1) -> float:
    """Seconds per call, at least `min_reps` calls and `min_time` seconds."""
    for _ in range(warmup):
        fn()
    reps, t0 = 0, time.perf_counter()
    while reps < min_reps or time.perf_counter() - t0 < min_time:
        fn()
        reps += 1
    return (time.perf_counter() - t0) / reps


def bench_vector(n: int, min_time: float, **kw) -> float:
    from drivelab.envs.drive import DriveVectorEnv

    env = DriveVectorEnv(n, style="road", action_mode="steer", termination="intervene", **kw)
    env.reset(seed=0)
    phase = np.arange(n) * 0.1
    t = [0]

    def step():
        t[0] += 1
        env.step((0.3 * np.sin(0.05 * t[0] + phase)).astype(np.float32)[:, None])

    return n / timed(step, min_time)


_RL_SCRIPT = """
import sys, time, json
import gymnasium as gym, numpy as np, drivelab
n, seconds, kind = int(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
kw = dict(obs_mode=["camera", "rays"], camera_shape=(64, 64)) if n > 1 else dict(obs_mode="camera", camera_shape=(80, 80))
kw.update(action_mode="steer", tracks="road/train")
if kind == "no-reset":
    kw.update(termination="intervene", tracks=[0, 1, 2, 3])
t_start = time.perf_counter()
env = (gym.make_vec("drivelab/Road-v0", num_envs=n, vectorization_mode="vector_entry_point", **kw) if n > 1
       else gym.make("drivelab/Road-v0", **kw))
env.reset(seed=0)
env.action_space.seed(0)
def window(seconds):
    steps = ends = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        steps += 1
        done = np.asarray(term) | np.asarray(trunc)
        ends += int(done.sum())
        if n == 1 and done:
            env.reset()
    return steps, ends, time.perf_counter() - t0
steps, ends, _ = window(seconds)
wall = time.perf_counter() - t_start  # construction and the first reset (new tracks) included
later, _, later_s = window(seconds)  # the same process afterwards: its TrackBank holds what it met
print(json.dumps({"steps_per_s": n * steps / wall, "episode_ends": ends, "steps": steps,
                  "steady_steps_per_s": n * later / later_s}))
"""


def bench_rl_workload(n: int, seconds: float, kind: str, cache_dir: str) -> dict:
    """One fresh process: make the env, reset, random actions for ``seconds``."""
    import subprocess
    import sys

    env = {**os.environ, "DRIVELAB_CACHE_DIR": cache_dir}
    out = subprocess.run([sys.executable, "-c", _RL_SCRIPT, str(n), str(seconds), kind], capture_output=True,
                         text=True, env=env, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def bench_single_drivelab(min_time: float) -> float:
    import gymnasium as gym

    import drivelab  # noqa: F401

    env = gym.make("drivelab/Road-v0", obs_mode="camera", camera_shape=(80, 80), termination="intervene",
                   max_episode_steps=10**9)
    env.reset(seed=0)
    a = np.array([0.0, 0.5], np.float32)
    return 1.0 / timed(lambda: env.step(a), min_time, warmup=5)


def _car_racing_action(t: int) -> np.ndarray:
    return np.array([0.3 * np.sin(0.05 * t), 0.3, 0.0], np.float32)


def _car_racing(workers: int | None = None):
    """CarRacing-v3, single or in an AsyncVectorEnv; None (with a note) without box2d."""
    try:
        import gymnasium as gym

        if workers is None:
            return gym.make("CarRacing-v3")
        return gym.make_vec("CarRacing-v3", num_envs=workers, vectorization_mode="async")
    except Exception as exc:  # noqa: BLE001 - box2d is the optional 'bench' extra
        print(f"  CarRacing-v3 unavailable ({exc}); install the 'bench' extra")
        return None


def bench_car_racing(min_time: float) -> float | None:
    env = _car_racing()
    if env is None:
        return None
    env.reset(seed=0)
    t = [0]

    def step():
        t[0] += 1
        _, _, term, trunc, _ = env.step(_car_racing_action(t[0]))
        if term or trunc:
            env.reset()

    return 1.0 / timed(step, min_time, warmup=20)


def bench_car_racing_async(min_time: float, workers: int = 2) -> float | None:
    venv = _car_racing(workers)
    if venv is None:
        return None
    venv.reset(seed=0)
    t = [0]

    def step():
        t[0] += 1
        venv.step(np.stack([_car_racing_action(t[0])] * workers))

    rate = workers / timed(step, min_time, warmup=20)
    venv.close()
    return rate


def bench_car_racing_reset(min_time: float) -> float | None:
    env = _car_racing()
    if env is None:
        return None
    seed = [0]

    def reset():
        seed[0] += 1
        env.reset(seed=seed[0])

    return timed(reset, min_time)


def bench_resets(min_time: float) -> dict:
    from drivelab.sim.bank import TrackBank
    from drivelab.sim.tracks import make_track
    from drivelab.sim.world import World

    out = {}
    world = World(256, TrackBank(capacity=512))
    world.reset(np.arange(256), [("road", i) for i in range(256)])
    rng = np.random.default_rng(0)

    def cached():
        cars = rng.integers(0, 256, size=1)
        world.reset(cars, [int(world.slots[int(rng.integers(0, 256))])])

    out["reset onto a cached track (one car)"] = timed(cached, min_time)
    for style in ("road", "circuit", "ninety"):
        seeds = iter(range(5000, 100000))
        out[f"{style}: generate a new track"] = timed(lambda: make_track(style, next(seeds)), min_time)
        bank = TrackBank(capacity=4, cache=False)
        seeds2 = iter(range(5000, 100000))
        out[f"{style}: new track + raster (cache miss)"] = timed(lambda: bank.slot(style, next(seeds2)), min_time)
    import tempfile

    from drivelab.sim.cache import RasterCache

    with tempfile.TemporaryDirectory() as tmp:
        TrackBank(capacity=64, cache=RasterCache(tmp)).slot("road", 0)
        for seed in range(1, 40):
            TrackBank(capacity=1, cache=RasterCache(tmp)).slot("road", seed)
        warm = TrackBank(capacity=2, cache=RasterCache(tmp))
        seeds3 = iter(list(range(40)) * 1000)
        out["road: new to this process, warm disk cache"] = timed(lambda: warm.slot("road", next(seeds3)), min_time)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="shorter timings (noisier)")
    parser.add_argument("--json-out", help="write the results as JSON here")
    args = parser.parse_args()
    min_time = 0.5 if args.quick else 2.0

    import numba

    import drivelab

    print(f"drivelab {drivelab.__version__} on {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores, numba threads {numba.get_num_threads()}, Python {platform.python_version()}")
    results: dict = {"drivelab_version": drivelab.__version__, "numba_threads": numba.get_num_threads(),
                     "cores": os.cpu_count(), "vector": {}, "single": {}, "reset_s": {}}
    configs = {
        "rays only": dict(obs_mode="rays"),
        "64x64 camera + rays": dict(obs_mode=["camera", "rays"], camera_shape=(64, 64)),
        "80x80 camera": dict(obs_mode="camera", camera_shape=(80, 80)),
        "3 cameras 160x320": dict(obs_mode="camera", camera_shape=(160, 320), cameras=("left", "center", "right")),
    }
    sizes = (1, 64, 256, 1024)
    print("\nDriveVectorEnv.step, env-steps/s (obs and infos included)")
    print(f"{'config':<22}" + "".join(f"{'N=' + str(n):>12}" for n in sizes))
    for name, kw in configs.items():
        row = {}
        for n in sizes:
            t = min_time if n * (kw.get("camera_shape", (1, 1))[0] * kw.get("camera_shape", (1, 1))[1]) < 3e7 \
                else min_time / 4
            row[n] = bench_vector(n, t, **kw)
        results["vector"][name] = row
        print(f"{name:<22}" + "".join(f"{row[n]:>12,.0f}" for n in sizes), flush=True)

    print("\nSingle env through gymnasium.make, 80x80 camera")
    single = bench_single_drivelab(min_time)
    racing = bench_car_racing(min_time)
    results["single"] = {"drivelab": single, "CarRacing-v3": racing}
    print(f"  drivelab/Road-v0        {single:>10,.0f} steps/s")
    if racing:
        print(f"  CarRacing-v3 (96x96)    {racing:>10,.0f} steps/s   ratio {single / racing:,.1f}x")
    racing_async = bench_car_racing_async(min_time)
    best_cam = max(results["vector"]["80x80 camera"].values())
    results["batched"] = {"drivelab 80x80 camera, best N": best_cam, "CarRacing-v3 AsyncVectorEnv(2)": racing_async}
    print("\nBatched camera env-steps/s")
    print(f"  drivelab 80x80, best N  {best_cam:>10,.0f}")
    if racing_async:
        print(f"  CarRacing-v3 async x2   {racing_async:>10,.0f}   ratio {best_cam / racing_async:,.1f}x")

    print("\nRL workload: random steering, terminate, road/train (fresh process, env construction included)")
    import tempfile

    rl = {}
    seconds = 4.0 if args.quick else 10.0
    with tempfile.TemporaryDirectory() as cache:
        for n, label in ((256, "vector N=256, 64x64 camera + rays"), (1, "single env gym.make, 80x80 camera")):
            base = bench_rl_workload(n, seconds, "no-reset", cache)["steps_per_s"]
            shutil.rmtree(cache, ignore_errors=True)
            cold = bench_rl_workload(n, seconds, "resets", cache)
            warm = bench_rl_workload(n, seconds, "resets", cache)
            rl[label] = {"no-reset": base, "cold cache": cold["steps_per_s"], "warm cache": warm["steps_per_s"],
                         "steady": warm["steady_steps_per_s"],
                         "episode ends per 1k steps": 1000 * warm["episode_ends"] / max(warm["steps"] * n, 1)}
            print(f"  {label:<36} no resets {base:>9,.0f}   cold cache {cold['steps_per_s']:>9,.0f} "
                  f"({cold['steps_per_s'] / base:.0%})   warm cache {warm['steps_per_s']:>9,.0f} "
                  f"({warm['steps_per_s'] / base:.0%})   then {warm['steady_steps_per_s']:>9,.0f} "
                  f"({warm['steady_steps_per_s'] / base:.0%})   {rl[label]['episode ends per 1k steps']:.1f} resets "
                  "per 1k env-steps", flush=True)
    results["rl_workload"] = rl

    print("\nReset cost")
    resets = bench_resets(min_time / 2)
    car_reset = bench_car_racing_reset(min_time / 2)
    if car_reset:
        resets["CarRacing-v3 reset (new track)"] = car_reset
    results["reset_s"] = resets
    for k, v in resets.items():
        print(f"  {k:<40} {v * 1e3:>9.3f} ms")

    targets = [
        ("rays only, N=1024 >= 500,000", results["vector"]["rays only"][1024], 500_000),
        ("64x64 camera + rays, N=256 >= 50,000", results["vector"]["64x64 camera + rays"][256], 50_000),
        ("single env 80x80 >= 3,000 steps/s", single, 3_000),
        ("RL workload N=256, warm cache >= 80 % of no-reset",
         rl["vector N=256, 64x64 camera + rays"]["warm cache"] / rl["vector N=256, 64x64 camera + rays"]["no-reset"],
         0.8),
        ("RL workload N=256, after its first window >= 80 %",
         rl["vector N=256, 64x64 camera + rays"]["steady"] / rl["vector N=256, 64x64 camera + rays"]["no-reset"], 0.8),
        ("RL workload single env >= 3,000 steps/s", rl["single env gym.make, 80x80 camera"]["warm cache"], 3_000),
    ]
    if racing:
        targets.append(("single env >= 25x CarRacing-v3", single / racing, 25))
        targets.append(("RL workload single env >= 25x CarRacing-v3",
                        rl["single env gym.make, 80x80 camera"]["warm cache"] / racing, 25))
    if racing_async:
        targets.append(("batched camera >= 100x CarRacing async", best_cam / racing_async, 100))
    print("\nTargets")
    for name, got, want in targets:
        mark = "met" if got >= want else f"missed ({got / want:.0%} of target)"
        print(f"  {name:<42} {got:>12,.1f}   {mark}")
    results["targets"] = {name: {"measured": got, "target": want} for name, got, want in targets}
    if args.json_out:
        with open(args.json_out, "w") as fh:
            json.dump(results, fh, indent=2, default=str)


if __name__ == "__main__":
    main()
