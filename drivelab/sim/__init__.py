"""The simulator: tracks, distance-field rasters, TrackBank, vehicle, World, sensors.

No torch and no gymnasium here. Hot loops are numba kernels (``cache=True``) that run
in parallel over cars; set their thread count explicitly when torch shares the cores.
"""

import numba


def set_num_threads(n: int) -> int:
    """Threads for the simulator's parallel kernels (at most the cores numba saw at start).

    Results do not depend on it: every car is computed independently.
    """
    limit = numba.config.NUMBA_NUM_THREADS
    if not 1 <= n <= limit:
        raise ValueError(f"num threads must be in 1..{limit}, got {n}")
    numba.set_num_threads(n)
    return n
