"""The predictor server (the RC-car thesis's §3.6.2): a driver behind a ZeroMQ ROUTER socket.

``Predictor`` turns one request into one command: it hands the frame to the driver
exactly as the simulator would (so the driver's own preprocessing runs: JPEG round
trip at the recorded quality, crop, resize, frame memory), applies the control mode and
times the model. Each car gets its own copy of the driver's per-run state (frame memory,
previous action, speed-controller integral), so several cars can share one server: a car
is the name a request gives (``car``), else the client's ZeroMQ identity. The states are
bounded: one idle for ``idle_s`` seconds is dropped, and beyond ``max_clients`` the one
used longest ago makes room, so short-lived or reconnecting clients cannot grow the
server without end.

``serve`` is the loop: a ROUTER socket (a client that dies mid-request cannot wedge
it, unlike REP), polled with a timeout so SIGINT and SIGTERM stop it cleanly; a bad
request gets an error reply naming the problem, is logged, and the loop goes on. With
``record=DIR`` every frame and the car's state are written in the project's recording
format (labels: the car's own commands, i.e. the expert's), one episode per client,
so a drive on a real car becomes training data (and DAgger data).
"""

from __future__ import annotations

import copy
import signal
from collections import OrderedDict
import threading
import time
from pathlib import Path

import numpy as np

from ..envs import actions as A
from ..drivers.speed import SpeedController
from .protocol import MODES, ProtocolError, error_reply, parse_request, reply, require_camera_driver


class Predictor:
    """One driver answering requests from any number of clients."""

    def __init__(self, driver, target_speed: float = 8.0, share: float = 0.5, record: str | Path | None = None,
                 max_clients: int = 64, idle_s: float = 300.0, clock=time.monotonic):
        require_camera_driver(driver, "the predictor")
        if not 0.0 <= share <= 1.0:
            raise ValueError(f"share must be in [0, 1], got {share}")
        if not (isinstance(max_clients, int) and max_clients >= 1):
            raise ValueError(f"max_clients must be a whole number >= 1, got {max_clients!r}")
        if not (np.isfinite(idle_s) and idle_s > 0):
            raise ValueError(f"idle_s must be a positive number of seconds, got {idle_s!r}")
        self.max_clients, self.idle_s, self.clock = max_clients, float(idle_s), clock
        self.template = driver
        self.camera_shape = tuple(int(s) for s in driver.camera_shape)
        self.action_mode = driver.action_mode
        self.target_speed = float(target_speed)
        self.share = float(share)
        self.clients: OrderedDict[tuple, dict] = OrderedDict()  # car -> its state, least recently used first
        self.cars_seen = self.evicted = 0
        self.writer = None
        if record is not None:
            from ..data.udacity import UdacityWriter

            self.writer = UdacityWriter(record, ("center",), "jpg", info={"source": "drivelab serve",
                                                                          "driver": self.info()["driver"]})
        self.requests = self.errors = 0

    def info(self) -> dict:
        cfg = self.template.config() if hasattr(self.template, "config") else {}
        return {"driver": {"camera_shape": list(self.camera_shape), "action_mode": self.action_mode,
                           "throttle": "model" if self.action_mode == "continuous" else "controller",
                           "model": cfg.get("model", {}).get("name") if isinstance(cfg.get("model"), dict) else None},
                "modes": list(MODES), "target_speed": self.target_speed, "share": self.share,
                "max_clients": self.max_clients, "idle_s": self.idle_s,
                "recording": self.writer is not None}

    def _client(self, who: bytes, car: str | None = None) -> dict:
        key = ("car", car) if car else ("connection", who)
        now = self.clock()
        while self.clients:  # drop the states idle too long (the oldest first)
            oldest = next(iter(self.clients))
            if now - self.clients[oldest]["seen"] <= self.idle_s:
                break
            del self.clients[oldest]
            self.evicted += 1
        if key in self.clients:
            self.clients.move_to_end(key)
        else:
            if len(self.clients) >= self.max_clients:
                self.clients.popitem(last=False)
                self.evicted += 1
            driver = copy.deepcopy(self.template)  # the template stays fresh for the next car
            driver.reset(1)
            self.clients[key] = {"driver": driver, "speed": SpeedController(self.target_speed),
                                 "episode": self.cars_seen, "frames": 0}
            self.cars_seen += 1
        self.clients[key]["seen"] = now
        return self.clients[key]

    def handle(self, who: bytes, parts: list[bytes]) -> tuple[bytes, str | None]:
        """(reply, None) for a good request, (error reply, the problem) for a bad one; never
        raises on input."""
        self.requests += 1
        try:
            header, frame = parse_request(parts)
            if frame is None:
                return reply(**self.info()), None
            if tuple(frame.shape[:2]) != self.camera_shape:
                raise ProtocolError(f"frame of {frame.shape[0]}x{frame.shape[1]}, the driver sees "
                                    f"{self.camera_shape[0]}x{self.camera_shape[1]} frames")
            return reply(**self.predict(who, frame, header["state"], header["mode"], header.get("car"))), None
        except ProtocolError as exc:
            self.errors += 1
            return error_reply(str(exc)), str(exc)
        except Exception as exc:  # noqa: BLE001 - whatever a request does, the server answers and goes on
            self.errors += 1
            problem = f"the request could not be answered: {type(exc).__name__}: {exc}"
            return error_reply(problem), problem

    def predict(self, who: bytes, frame: np.ndarray, state: dict, mode: str, car: str | None = None) -> dict:
        c = self._client(who, car)
        t0 = time.perf_counter()
        action = c["driver"].act(frame[None], None)
        latency_ms = (time.perf_counter() - t0) * 1e3
        steer, throttle, hold, _ = A.to_controls(self.action_mode, action, 1, self.target_speed)
        m_steer = float(steer[0])
        if throttle is None:  # steering-only model: a PI controller holds the target speed
            m_throttle, throttle_source = c["speed"].update(float(state["speed"])), "controller"
        else:
            m_throttle, throttle_source = float(throttle[0]), "model"
        e_steer, e_throttle = float(state["steering"]), float(state["throttle"])
        if mode == "model_drives":
            out = (m_steer, m_throttle, {"steering": "model", "throttle": throttle_source})
        elif mode == "model_steers":
            out = (m_steer, e_throttle, {"steering": "model", "throttle": "expert"})
        elif mode == "expert":
            out = (e_steer, e_throttle, {"steering": "expert", "throttle": "expert"})
        else:
            w = self.share
            out = (w * m_steer + (1 - w) * e_steer, w * m_throttle + (1 - w) * e_throttle,
                   {"steering": "shared", "throttle": "shared"})
        if self.writer is not None:
            self.writer.write(c["episode"] * 100_000 + c["frames"], {"center": frame}, e_steer,
                              max(e_throttle, 0.0), max(-e_throttle, 0.0), float(state["speed"]), episode=c["episode"])
        c["frames"] += 1
        return {"steering": float(np.clip(out[0], -1, 1)), "throttle": float(np.clip(out[1], -1, 1)),
                "gear": int(state["gear"]), "mode": mode, "source": out[2],
                "model": {"steering": m_steer, "throttle": m_throttle}, "latency_ms": round(latency_ms, 3)}

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
            self.writer = None


def serve(predictor: Predictor, bind: str = "tcp://127.0.0.1:5555", stop: threading.Event | None = None,
          log=print, ready=None, max_requests: int | None = None) -> dict:
    """Answer requests until SIGINT/SIGTERM, ``stop`` is set, or ``max_requests``."""
    import zmq

    stop = stop or threading.Event()
    previous = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, lambda *_: stop.set())
    ctx = zmq.Context()
    sock = ctx.socket(zmq.ROUTER)
    sock.setsockopt(zmq.LINGER, 0)
    try:
        sock.bind(bind)
    except zmq.ZMQError as exc:
        sock.close()
        ctx.term()
        raise ValueError(f"cannot bind {bind}: {exc}") from None
    endpoint = sock.getsockopt_string(zmq.LAST_ENDPOINT)
    log(f"serving on {endpoint} ({predictor.action_mode} driver, frames "
        f"{predictor.camera_shape[0]}x{predictor.camera_shape[1]})")
    if ready is not None:
        ready(endpoint)
    poller = zmq.Poller()
    poller.register(sock, zmq.POLLIN)
    try:
        while not stop.is_set() and (max_requests is None or predictor.requests < max_requests):
            if not poller.poll(100):
                continue
            msg = sock.recv_multipart()
            # REQ clients put an empty delimiter after their identity; DEALER clients may not
            who, rest = msg[0], msg[1:]
            envelope = [who, b""] if rest and rest[0] == b"" else [who]
            body = rest[1:] if rest and rest[0] == b"" else rest
            answer, problem = predictor.handle(who, body)
            if problem is not None:
                log(f"bad request from client {who.hex()}: {problem}")
            sock.send_multipart(envelope + [answer])
    finally:
        sock.close()
        ctx.term()
        predictor.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    summary = {"requests": predictor.requests, "errors": predictor.errors, "clients": predictor.cars_seen,
               "evicted": predictor.evicted}
    log(f"stopped: {summary['requests']} requests ({summary['errors']} bad) from {summary['clients']} clients")
    return summary
