"""The simulator: tracks, distance-field rasters, TrackBank, vehicle, World, sensors.

No torch and no gymnasium here. Hot loops are numba kernels (``cache=True``) that run
in parallel over cars. Threads: by default (:func:`auto_threads`) the kernels use the
cores other processes leave idle, re-counted twice a second, because parallel
kernels on a busy machine wait for their slowest thread and run several times slower
than on one thread. :func:`set_num_threads` fixes the count instead (``--threads``).
Results never depend on the thread count: every car is computed independently.

The parallel kernels are declared with :func:`parallel_kernel`, which also keeps a
one-thread twin of each for processes forked after the kernels ran (gymnasium's async
vector env forks its workers).
"""

import functools
import os
import time
import types

import numba

_state = {"explicit": None, "auto": None, "checked": -1e9, "busy": []}
RECHECK_S = 0.5  # how often the idle cores are counted; the last 3 counts decide (a blip does not)


def set_num_threads(n: int | None) -> int | None:
    """Fix the simulator's threads (at most the cores numba saw at start); None: automatic."""
    limit = numba.config.NUMBA_NUM_THREADS
    if n is not None and not 1 <= n <= limit:
        raise ValueError(f"num threads must be in 1..{limit}, got {n}")
    _state["explicit"] = n
    if n is not None:
        numba.set_num_threads(n)
    return n


def fixed_num_threads() -> int | None:
    """The count :func:`set_num_threads` fixed; None: automatic."""
    return _state["explicit"]


def _own_running() -> int:
    """Threads of this process running right now (its spinning kernel workers count)."""
    n = 0
    for task in os.listdir("/proc/self/task"):
        try:
            with open(f"/proc/self/task/{task}/stat") as f:
                n += f.read().rsplit(")", 1)[1].split()[0] == "R"
        except (OSError, IndexError):
            pass
    return n


def _busy_elsewhere() -> float:
    """Runnable threads of other processes right now (Linux: /proc/loadavg less this
    process's own), else the 1-minute load average less this process's one thread."""
    try:
        with open("/proc/loadavg") as f:
            running = int(f.read().split()[3].split("/")[0])
        return max(0.0, running - max(_own_running(), 1))
    except (OSError, ValueError, IndexError):
        try:
            return max(0.0, os.getloadavg()[0] - 1.0)
        except OSError:
            return 0.0


def auto_threads() -> int:
    """The thread count the kernels use now: the fixed one, else the idle cores (>= 1)."""
    if _state["explicit"] is not None:
        return _state["explicit"]
    now = time.monotonic()
    if now - _state["checked"] >= RECHECK_S:
        limit = numba.config.NUMBA_NUM_THREADS
        _state["busy"] = (_state["busy"] + [_busy_elsewhere()])[-3:]
        _state["auto"] = int(max(1, min(limit, round(limit - min(_state["busy"])))))
        _state["checked"] = now
    return _state["auto"]


def apply_threads() -> int:
    """Set the calling thread's numba thread count for the kernels that follow."""
    n = auto_threads()
    if numba.get_num_threads() != n:
        numba.set_num_threads(n)
    return n


# "launched": this process ran a parallel kernel; "forked": it was forked from one that had
# (set once at fork, so a kernel call asks no system call)
_fork = {"launched": False, "forked": False}


def _after_fork_in_child() -> None:
    _fork["forked"] = _fork["forked"] or _fork["launched"]


os.register_at_fork(after_in_child=_after_fork_in_child)


def parallel_kernel(fn):
    """``njit(cache=True, parallel=True)``, run one-threaded in a process forked from one
    whose parallel kernels already ran.

    GNU OpenMP, numba's threading layer on most Linux machines, aborts a forked child that
    starts a parallel region after its parent did; such a child runs the same kernel
    compiled without ``parallel`` (``prange`` runs as ``range``: the same numbers, every
    car being computed on its own). The twin has its own name so the two never share a
    cache file."""
    parallel = numba.njit(cache=True, parallel=True)(fn)
    twin = types.FunctionType(fn.__code__, fn.__globals__, fn.__name__ + "_one_thread", fn.__defaults__,
                              fn.__closure__)
    twin.__qualname__ = fn.__qualname__ + "_one_thread"
    one_thread = numba.njit(cache=True)(twin)

    @functools.wraps(fn)
    def kernel(*args):
        if _fork["forked"]:
            return one_thread(*args)
        _fork["launched"] = True
        return parallel(*args)

    kernel.parallel, kernel.one_thread = parallel, one_thread
    return kernel
