"""Predictor server throughput and latency: requests/s, p50 and p99 round trip.

    python benchmarks/bench_serve.py [--requests 300] [--json-out FILE]

Two drivers, untrained (speed does not depend on the weights): PilotNet at 120x160
frames (Donkey's; cropped and resized to 66x200 as behavior cloning trains it, JPEG
round trip included) and the neuroevolution study's CNN at 80x80 (15 steering bins). For each, a
``drivelab serve`` process on 127.0.0.1, then 1 and 4 clients (threads, each its own
REQ socket) sending random frames. The floor is the same driver's ``act`` on one frame
in this process, with no transport: the ratio says what the server and ZeroMQ cost.

Then the server's memory under churn: ``--memory-clients`` (10,000) short-lived clients,
each a new REQ socket (a new ZeroMQ identity, no car name: the worst case) sending one
frame, against the PilotNet server; its resident memory after the first 200 clients (the
per-car states already at their cap) and after all of them, and their ratio (flat: <= 1.10).
"""

from __future__ import annotations

import argparse
import json
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def drivers():
    from drivelab.drivers.policy import TorchDriver
    from drivelab.drivers.preprocess import Preprocess

    yield "PilotNet 120x160", TorchDriver({"name": "pilotnet", "input_shape": [66, 200], "outputs": 1}, "camera",
                                          "steer", camera_shape=(120, 160), output="clip",
                                          preprocessing=Preprocess(70, 25, (66, 200), 90).to_dict())
    yield "seed001 CNN 80x80", TorchDriver({"name": "atari_cnn", "input_shape": [80, 80], "outputs": 15}, "camera",
                                           "discrete", camera_shape=(80, 80))


def direct(driver, n: int) -> list[float]:
    frame = np.random.default_rng(0).integers(0, 255, (1, *driver.camera_shape, 3), dtype=np.uint8)
    driver.reset(1)
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        driver.act(frame, None)
        out.append(time.perf_counter() - t0)
    return out


def clients(address: str, shape, n_clients: int, n: int) -> tuple[float, list[float]]:
    from drivelab.serve.connector import Connector

    lat: list[float] = []
    lock = threading.Lock()

    def one(k: int) -> None:
        conn = Connector(address, timeout_ms=30000)
        frames = np.random.default_rng(k).integers(0, 255, (8, *shape, 3), dtype=np.uint8)
        mine = []
        try:
            conn.predict(frames[0], {"speed": 1.0})  # warm: the server builds this client's driver
            for i in range(n):
                t0 = time.perf_counter()
                assert conn.predict(frames[i % 8], {"speed": 1.0})["ok"]
                mine.append(time.perf_counter() - t0)
        finally:
            conn.shutdown()
        with lock:
            lat.extend(mine)

    threads = [threading.Thread(target=one, args=(k,)) for k in range(n_clients)]
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return n_clients * n / (time.perf_counter() - t0), lat


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS")


def churn(address: str, shape, n: int) -> None:
    import zmq

    from drivelab.serve.protocol import predict_request

    ctx = zmq.Context.instance()
    parts = predict_request(np.zeros((*shape, 3), np.uint8), {"speed": 1.0})
    for _ in range(n):
        s = ctx.socket(zmq.REQ)
        s.setsockopt(zmq.LINGER, 0)
        s.connect(address)
        s.send_multipart(parts)
        assert s.poll(30000) and json.loads(s.recv())["ok"]
        s.close()


def start_server(path: Path) -> tuple[subprocess.Popen, int]:
    """``drivelab serve`` on a free port, once it says it is serving."""
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "drivelab.cli", "serve", str(path), "--bind",
                             f"tcp://127.0.0.1:{port}", "--threads", "1"], stderr=subprocess.PIPE, text=True)
    for line in proc.stderr:
        if "serving on" in line:
            break
    return proc, port


def memory_under_churn(path: Path, shape, n: int) -> dict:
    proc, port = start_server(path)
    try:
        address = f"tcp://127.0.0.1:{port}"
        churn(address, shape, 200)
        before = rss_mb(proc.pid)
        t0 = time.perf_counter()
        churn(address, shape, n)
        after = rss_mb(proc.pid)
        row = {"clients": n, "rss_mb_after_200": before, "rss_mb_after_all": after, "ratio": after / before,
               "clients_per_s": n / (time.perf_counter() - t0)}
        print(f"memory: {n:,} short-lived clients: server RSS {before:.0f} MB after 200, {after:.0f} MB after all "
              f"(ratio {after / before:.3f}; {row['clients_per_s']:.0f} clients/s)", flush=True)
        return row
    finally:
        proc.terminate()
        proc.communicate(timeout=60)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--requests", type=int, default=300, help="per client")
    ap.add_argument("--memory-clients", type=int, default=10_000, help="short-lived clients of the memory row "
                                                                         "(0: skip it)")
    ap.add_argument("--json-out", default=None)
    args = ap.parse_args()
    import torch

    from drivelab.drivers.saved import save_driver

    torch.set_num_threads(1)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, drv in drivers():
            path = save_driver(drv, Path(tmp) / f"{len(rows)}.pt")
            d = direct(drv, args.requests)
            floor = 1.0 / np.median(d)
            proc, port = start_server(path)
            try:
                for n_clients in (1, 4):
                    rate, lat = clients(f"tcp://127.0.0.1:{port}", drv.camera_shape, n_clients, args.requests)
                    p50, p99 = np.percentile(lat, 50) * 1e3, np.percentile(lat, 99) * 1e3
                    rows.append({"driver": name, "clients": n_clients, "requests_per_s": rate, "p50_ms": p50,
                                 "p99_ms": p99, "direct_act_per_s": floor, "ratio_vs_direct": rate / floor})
                    print(f"{name:18s} {n_clients} client(s): {rate:7.0f} requests/s  p50 {p50:6.2f} ms  "
                          f"p99 {p99:6.2f} ms   direct act {floor:7.0f}/s  ratio {rate / floor:.2f}", flush=True)
            finally:
                proc.terminate()
                proc.communicate(timeout=60)
        if args.memory_clients:
            first = next(drivers())
            rows.append({"driver": first[0], "memory": memory_under_churn(save_driver(first[1], Path(tmp) / "m.pt"),
                                                                           first[1].camera_shape, args.memory_clients)})
    print("torch threads: 1 in the server and here; server and clients share the machine's cores")
    if args.json_out:
        Path(args.json_out).write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
