"""Regenerate the pictures in the README: python docs/make_images.py"""

from pathlib import Path

import imageio.v3 as iio
import numpy as np

import drivelab  # noqa: F401
from drivelab.drivers import PurePursuit
from drivelab.envs.drive import DriveVectorEnv

HERE = Path(__file__).parent / "img"


def main():
    HERE.mkdir(exist_ok=True)
    rows, obs_row = [], []
    for style, seed, steps in (("road", 2000, 260), ("circuit", 2003, 200), ("ninety", 2005, 180)):
        env = DriveVectorEnv(1, style=style, obs_mode="camera", camera_shape=(120, 160), cameras=("left", "center", "right"),
                             termination="intervene", tracks=[seed], render_mode="rgb_array")
        obs, _ = env.reset(seed=0)
        expert = PurePursuit()
        for _ in range(steps):
            obs, *_ = env.step(expert.act(obs, env.privileged()))
        rows.append(env.render())
        obs_row.append(np.concatenate([obs[k][0] for k in ("camera_left", "camera_center", "camera_right")], axis=1))
    iio.imwrite(HERE / "frames.png", np.concatenate(rows, axis=0))
    iio.imwrite(HERE / "cameras.png", np.concatenate(obs_row, axis=0))


if __name__ == "__main__":
    main()
