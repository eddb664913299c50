"""Running a study's plan: locally (one job at a time, or a process pool) or on Ray.

A job that finished (its result.json, or a recording's ``.complete``) is never run again;
a run that checkpointed resumes from its checkpoint; a recording cut off is recorded
afresh (it takes seconds). So a study stopped at any point continues where it stopped.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path

from .plan import Job, StudyConfig, only, plan


def run_job(job: Job, threads: int | None = None, progress=None, log=None) -> dict:
    """Do one job (in this process) and return what it reports."""
    if job.kind == "recording":
        return _record(job)
    from .. import learn
    from ..learn.rundir import RunDir

    rd = RunDir(job.out)
    resume = rd.checkpoint_path.is_file()
    settings = dict(job.settings)
    if threads is not None and "threads" in learn.METHODS[job.method].config.model_fields:
        settings["threads"] = threads
    if resume:
        config = learn.make_config(job.method, resume_from=job.out, threads=settings.get("threads"))
    else:
        rd.discard_unstarted()
        config = learn.make_config(job.method, job.preset, **settings)
    return learn.run(config, job.out, resume=resume, progress=progress, log=log).result


def _record(job: Job) -> dict:
    from ..data.record import record
    from ..drivers.experts import HumanLike, _Expert
    from ..drivers.saved import load_driver

    s = job.settings
    if job.out.exists():  # a recording cut off: record it again
        shutil.rmtree(job.out)
    driver = load_driver(s["driver"], seed=s["seed"])
    if s["demonstrator"] == "human-like":
        if not isinstance(driver, _Expert):
            raise ValueError(f"{job.key}: demonstrator human-like wraps a programmed expert, not {s['driver']!r}")
        driver = HumanLike(driver, seed=s["seed"])
    summary = record(driver, job.out, style=s["style"], tracks=s["tracks"] or f"{s['style']}/train", laps=s["laps"],
                     camera_shape=tuple(s["camera_shape"]), every=s["every"], recovery=s["recovery"],
                     seed=s["seed"], realism=s["realism"])
    (job.out / ".complete").write_text(json.dumps(summary) + "\n")
    return summary


def _pool_job(job: Job, threads: int) -> tuple[str, dict]:
    return job.key, run_job(job, threads=threads)


def run_study(study: StudyConfig, out: str | Path, backend: str = "local", workers: int = 1,
              address: str | None = None, progress=None, log=None, learners: list[str] | None = None) -> list[Job]:
    """Run every job not yet done, each after the jobs it needs (with ``learners``, only
    theirs and what they need: :func:`.plan.only`). Returns the whole plan.

    ``backend``: ``local`` (``workers`` jobs at once, each in its own process when more
    than one, the cores shared between them) or ``ray`` (``address`` joins a cluster;
    each job asks for the cores a local worker would get).
    """
    log = log or (lambda message: None)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    jobs = plan(study, out)
    (out / "study.json").write_text(json.dumps({"study": study.model_dump(), "jobs": [
        {"key": j.key, "out": str(j.out.relative_to(out)), "needs": j.needs, "estimate_s": round(j.estimate_s, 1)}
        for j in jobs]}, indent=1) + "\n")
    chosen = only(jobs, learners)
    todo = [j for j in chosen if not j.done]
    finished = {j.key for j in chosen if j.done}
    if len(todo) < len(chosen):
        log(f"{len(chosen) - len(todo)} of {len(chosen)} jobs already done: skipped")
    t0 = time.perf_counter()
    total = len(chosen)
    report = lambda: progress(len(finished), total, f"{len(finished)}/{total} jobs") if progress else None  # noqa: E731
    report()
    if backend == "local" and workers <= 1:
        for job in todo:
            log(f"{job.key}: starting")
            run_job(job, log=None)
            finished.add(job.key)
            log(f"{job.key}: done ({time.perf_counter() - t0:.0f} s into the study)")
            report()
        return jobs
    threads = max(1, (os.cpu_count() or 1) // max(workers, 1))
    if backend == "ray":
        from ..parallel.cluster import check_fits, ray_init

        ray = ray_init(address)
        check_fits(ray, 1, threads)  # a job must fit, or Ray waits forever
        remote = ray.remote(num_cpus=threads)(_pool_job)

        def finished_refs(refs):
            ready, _ = ray.wait(refs, num_returns=1)
            for ref in ready:
                ray.get(ref)  # a failed job stops the study with its error
            return ready

        _schedule(todo, finished, workers, lambda job: remote.remote(job, threads), finished_refs, report, log, t0)
        return jobs
    import multiprocessing as mp

    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
        def finished_futures(futures):
            done, _ = wait(futures, return_when=FIRST_COMPLETED)
            for fut in done:
                fut.result()
            return done

        _schedule(todo, finished, workers, lambda job: pool.submit(_pool_job, job, threads), finished_futures,
                  report, log, t0)
    return jobs


def _schedule(todo, finished, slots, submit, next_done, report, log, t0):
    """Keep ``slots`` jobs running, each started once what it needs is finished."""
    running: dict = {}
    waiting = list(todo)
    while waiting or running:
        for job in [j for j in waiting if all(n in finished for n in j.needs)][:slots - len(running)]:
            waiting.remove(job)
            running[submit(job)] = job
            log(f"{job.key}: starting")
        if not running:
            raise RuntimeError(f"jobs wait for jobs that cannot run: {', '.join(j.key for j in waiting)}")
        for handle in next_done(list(running)):
            job = running.pop(handle)
            finished.add(job.key)
            log(f"{job.key}: done ({time.perf_counter() - t0:.0f} s into the study)")
            report()
