"""drivelab: a lab for learning to drive end to end.

Importing drivelab registers its Gymnasium environments (``gym.register_envs(drivelab)``
documents that dependency)::

    import gymnasium as gym, drivelab
    gym.register_envs(drivelab)
    env = gym.make("drivelab/Road-v0", obs_mode="camera")
"""

__version__ = "0.1.0"

from . import envs  # noqa: E402,F401  (registers the env ids)
