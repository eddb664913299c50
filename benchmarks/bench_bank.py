"""Steady-state resets: the RL workload once a process has met its roads, by TrackBank size.

    python benchmarks/bench_bank.py [--capacity N ...] [--cars 256]

256 cars, 64x64 camera + rays, random steering, ``terminate``, tracks from
``road/train`` (the on-disk raster cache as it is). Each capacity runs in a fresh
process: 400 steps in, then 300 timed steps, against the no-reset set-up (``intervene``
on 4 tracks) measured right after in the same process. Capacity 0 is the env's default
(its track set, up to 4N tracks); 512 was the former default (2N).
"""

from __future__ import annotations

import argparse
import subprocess
import sys

_SCRIPT = """
import sys, time
import gymnasium as gym, drivelab
from drivelab.sim.bank import TrackBank
n, cap = int(sys.argv[1]), int(sys.argv[2])
kw = dict(obs_mode=["camera", "rays"], camera_shape=(64, 64), action_mode="steer")

def rate(env, warm, timed):
    env.reset(seed=0)
    env.action_space.seed(0)
    for _ in range(warm):
        env.step(env.action_space.sample())
    t0 = time.perf_counter()
    for _ in range(timed):
        env.step(env.action_space.sample())
    return n * timed / (time.perf_counter() - t0)

resets = rate(gym.make_vec("drivelab/Road-v0", num_envs=n, vectorization_mode="vector_entry_point",
                           tracks="road/train", bank=TrackBank(cap) if cap else None, **kw), 400, 300)
none = rate(gym.make_vec("drivelab/Road-v0", num_envs=n, vectorization_mode="vector_entry_point", tracks=[0, 1, 2, 3],
                         termination="intervene", **kw), 20, 300)
print(f"capacity {cap or 'default'}: resets {resets:,.0f}  no resets {none:,.0f}  ratio {resets / none:.0%}")
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--capacity", type=int, nargs="+", default=[512, 0, 512, 0], help="0: the env's default")
    ap.add_argument("--cars", type=int, default=256)
    args = ap.parse_args()
    for cap in args.capacity:
        out = subprocess.run([sys.executable, "-c", _SCRIPT, str(args.cars), str(cap)], capture_output=True, text=True,
                             check=True)
        print(out.stdout.strip().splitlines()[-1], flush=True)


if __name__ == "__main__":
    main()
