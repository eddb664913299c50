"""Independent tasks (one function over many inputs) on the same three backends.

``map_tasks(fn, items, backend)`` returns ``[fn(item) for item in items]`` in order:
``local`` in this process, ``pool`` in spawned processes, ``ray`` as Ray tasks
(``address`` joins a cluster). With GPUs each task gets one, assigned by the backend
(Ray's ``num_gpus=1``; a pool worker takes ``cuda:<its index mod the GPU count>``), never
by polling ``nvidia-smi``. ``fn`` must be importable (a module-level function).
"""

from __future__ import annotations

import multiprocessing as mp
import os
from concurrent.futures import ProcessPoolExecutor

import torch

BACKENDS = ("local", "pool", "ray")


def _init_pool_worker(threads: int, counter, n_gpus: int) -> None:
    torch.set_num_threads(threads)
    if n_gpus:
        with counter.get_lock():
            index = counter.value
            counter.value += 1
        os.environ["DRIVELAB_DEVICE"] = f"cuda:{index % n_gpus}"


def task_device(default: str = "auto") -> str:
    """The device a task should use: the one its backend assigned, else ``default``."""
    return os.environ.get("DRIVELAB_DEVICE", default)


def map_tasks(fn, items: list, backend: str = "local", workers: int | None = None, address: str | None = None,
              threads: int | None = None, on_done=None) -> list:
    """``fn`` over ``items`` on a backend; ``on_done(i, result)`` as each finishes."""
    items = list(items)
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; expected one of {', '.join(BACKENDS)}")
    if backend == "local" or not items:
        out = []
        for i, item in enumerate(items):
            out.append(fn(item))
            if on_done is not None:
                on_done(i, out[-1])
        return out
    n_gpus = torch.cuda.device_count()
    if backend == "pool":
        workers = workers or max(1, n_gpus or (os.cpu_count() or 1))
        threads = threads or max(1, (os.cpu_count() or 1) // workers)
        ctx = mp.get_context("spawn")
        counter = ctx.Value("i", 0)
        with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init_pool_worker,
                                 initargs=(threads, counter, n_gpus)) as pool:
            futures = [pool.submit(fn, item) for item in items]
            out = []
            for i, fut in enumerate(futures):
                out.append(fut.result())
                if on_done is not None:
                    on_done(i, out[-1])
            return out
    from .cluster import check_fits, ray_init

    ray = ray_init(address)
    check_fits(ray, 1, threads or 1)  # one task at a time must fit, or Ray waits forever
    gpus = 1 if ray.cluster_resources().get("GPU") else 0
    remote = ray.remote(num_cpus=threads or 1, num_gpus=gpus)(fn)
    refs = [remote.remote(item) for item in items]
    out = []
    for i, ref in enumerate(refs):
        out.append(ray.get(ref))
        if on_done is not None:
            on_done(i, out[-1])
    return out
