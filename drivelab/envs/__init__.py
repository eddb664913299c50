"""Gymnasium environments: ``drivelab/Road-v0``, ``drivelab/Circuit-v0``, ``drivelab/Ninety-v0``."""

from gymnasium.envs.registration import register, registry

from .drive import DriveCore, DriveEnv, DriveVectorEnv, OBS_MODES
from .actions import ACTION_MODES
from .rewards import REWARDS

ENV_IDS = {"road": "drivelab/Road-v0", "circuit": "drivelab/Circuit-v0", "ninety": "drivelab/Ninety-v0"}
DEFAULT_MAX_EPISODE_STEPS = 1200


def register_envs() -> None:
    for style, env_id in ENV_IDS.items():
        if env_id in registry:
            continue
        register(
            id=env_id,
            entry_point="drivelab.envs.drive:DriveEnv",
            vector_entry_point="drivelab.envs.drive:DriveVectorEnv",
            kwargs={"style": style},
            max_episode_steps=DEFAULT_MAX_EPISODE_STEPS,
        )


register_envs()

__all__ = ["DriveCore", "DriveEnv", "DriveVectorEnv", "ENV_IDS", "OBS_MODES", "ACTION_MODES", "REWARDS"]
