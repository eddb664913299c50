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
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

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
              threads: int | None = None, on_done=None, stop=None) -> list:
    """``fn`` over ``items`` on a backend; ``on_done(i, result)`` as each finishes.

    ``stop()``, asked before each item starts, ends the map early when true (a time
    budget): the items already running finish, and the results so far are returned, in
    order, the first ``len(result)`` items'. On ``pool`` and ``ray`` the items finish in any
    order (a freed slot takes the next item at once), so ``on_done`` may see them out of order."""
    items = list(items)
    stop = stop or (lambda: False)
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; expected one of {', '.join(BACKENDS)}")
    if backend == "local" or not items:
        out = []
        for i, item in enumerate(items):
            if stop():
                break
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
            return _in_order(items, workers, lambda item: pool.submit(fn, item), _finished_futures,
                             lambda fut: fut.result(), on_done, stop)
    from .cluster import check_fits, ray_init

    ray = ray_init(address)
    check_fits(ray, 1, threads or 1)  # one task at a time must fit, or Ray waits forever
    gpus = 1 if ray.cluster_resources().get("GPU") else 0
    remote = ray.remote(num_cpus=threads or 1, num_gpus=gpus)(fn)
    slots = workers or max(1, int(ray.cluster_resources().get("CPU", 1) // (threads or 1)))

    def finished_refs(refs):
        ready, _ = ray.wait(refs, num_returns=1)
        return ready

    return _in_order(items, slots, remote.remote, finished_refs, ray.get, on_done, stop)


def _finished_futures(futures):
    done, _ = wait(futures, return_when=FIRST_COMPLETED)
    return done


def _in_order(items, in_flight: int, submit, finished, result, on_done, stop) -> list:
    """Keep ``in_flight`` tasks running, topping up as any one finishes (``finished(handles)``
    blocks until at least one is done and returns those); submit no more once ``stop()`` says
    so. Every submitted item is waited for, so the results are a prefix of ``items``."""
    running, results, nxt = {}, {}, 0  # handle -> index, index -> result
    while nxt < len(items) or running:
        while nxt < len(items) and len(running) < in_flight and not stop():
            running[submit(items[nxt])] = nxt
            nxt += 1
        if not running:
            break
        for handle in finished(list(running)):
            i = running.pop(handle)
            results[i] = result(handle)
            if on_done is not None:
                on_done(i, results[i])
    return [results[i] for i in range(len(results))]
