"""Joining Ray: fail fast with a clear word instead of waiting on a cluster that is not
there, or on workers the cluster has no CPUs for (Ray queues such tasks forever)."""

from __future__ import annotations

import os
import socket


def ray_init(address: str | None = None):
    """Ray, initialised: ``address`` joins a running cluster (checked to answer within
    5 s), else a local Ray with this machine's cores. Returns the ``ray`` module."""
    try:
        import ray
    except ImportError:
        raise RuntimeError("the ray backend needs Ray: pip install 'drivelab[ray]'") from None
    if ray.is_initialized():
        return ray
    if address and address != "auto":
        host, _, port = address.removeprefix("ray://").rpartition(":")
        try:
            with socket.create_connection((host or "127.0.0.1", int(port)), timeout=5):
                pass
        except (OSError, ValueError) as exc:
            raise RuntimeError(f"--address {address}: no Ray cluster answers there "
                               f"({getattr(exc, 'strerror', None) or exc}); start one with 'ray start --head' "
                               "or give its address as host:port") from None
    if address:
        ray.init(address=address, log_to_driver=False, include_dashboard=False)
    else:
        ray.init(num_cpus=os.cpu_count() or 1, log_to_driver=False, include_dashboard=False)
    return ray


def check_fits(ray, workers: int, threads: int) -> int:
    """The cluster's CPUs; an error naming them when ``workers`` x ``threads`` is more."""
    cpus = int(ray.cluster_resources().get("CPU", 0))
    if workers * threads > cpus:
        raise ValueError(f"--workers {workers} with {threads} thread(s) each need {workers * threads} CPUs and the "
                         f"Ray cluster has {cpus}: Ray would wait for them forever; use --workers "
                         f"{max(cpus // threads, 1)} or fewer")
    return cpus
