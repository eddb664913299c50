"""drivelab: a lab for learning to drive end to end.

Importing drivelab registers its Gymnasium environments (``gym.register_envs(drivelab)``
documents that dependency)::

    import gymnasium as gym, drivelab
    gym.register_envs(drivelab)
    env = gym.make("drivelab/Road-v0", obs_mode="camera")

The simulator (``drivelab.sim``) needs neither gymnasium nor torch: without gymnasium
installed, importing drivelab registers nothing and ``drivelab.sim`` still works.
"""

__version__ = "0.1.0"

try:
    import gymnasium as _gymnasium  # noqa: F401
except ImportError:  # the simulator alone (numpy + numba)
    pass
else:
    from . import envs  # noqa: F401  (registers the env ids)
