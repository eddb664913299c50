"""The client side of the predictor (the RC-car thesis's §3.6.1): a car's loop asks, the server answers.

``Connector`` is a REQ socket with the Lazy Pirate recovery: every request waits at
most ``timeout_ms`` for its reply; a socket that missed one is closed and recreated
(a REQ socket that missed a reply can neither send nor receive again) and the request
is retried up to ``retries`` times. It is shaped like a Donkey Car part:
``run(image, speed, steering, throttle) -> (angle, throttle)`` for the vehicle loop, and
``shutdown()``. When the server cannot be reached, ``run`` returns a stop command
(0, 0) and counts it, so a car's loop never hangs on the network.

``drive_through_server`` is the sim connector: the built-in simulator's car driven by
whatever the server answers, with the same metrics as :func:`drivelab.eval.drive.drive`.
"""

from __future__ import annotations

import json
import os

import numpy as np

from .protocol import predict_request


class ServerUnavailable(RuntimeError):
    """No reply within the timeout after every retry."""


class Connector:
    def __init__(self, address: str = "tcp://127.0.0.1:5555", timeout_ms: int = 1000, retries: int = 3,
                 mode: str = "model_drives", car: str | None = None):
        import zmq

        self.zmq = zmq
        self.address, self.timeout_ms, self.retries, self.mode = address, int(timeout_ms), int(retries), mode
        # a name for the car, so the server keeps its state when a retry opens a new socket
        self.car = car or f"car-{os.getpid()}-{id(self):x}"
        self.ctx = zmq.Context()
        self.sock = None
        self.reconnects = self.failures = 0
        self._connect()

    def _connect(self) -> None:
        if self.sock is not None:
            self.sock.setsockopt(self.zmq.LINGER, 0)
            self.sock.close()
        self.sock = self.ctx.socket(self.zmq.REQ)
        self.sock.setsockopt(self.zmq.LINGER, 0)
        self.sock.connect(self.address)

    def request(self, parts: list[bytes]) -> dict:
        """Send a multipart request, return the reply; ServerUnavailable after the retries."""
        for attempt in range(self.retries + 1):
            self.sock.send_multipart(parts)
            if self.sock.poll(self.timeout_ms, self.zmq.POLLIN):
                return json.loads(self.sock.recv())
            self.reconnects += 1
            self._connect()  # Lazy Pirate: a REQ socket that missed its reply is stuck; start afresh
        raise ServerUnavailable(f"no reply from {self.address} within {self.timeout_ms} ms "
                                f"({self.retries + 1} tries)")

    def info(self) -> dict:
        return self.request([json.dumps({"type": "info"}).encode()])

    def predict(self, frame: np.ndarray, state: dict | None = None, mode: str | None = None) -> dict:
        return self.request(predict_request(frame, state, mode or self.mode, car=self.car))

    # -- a Donkey Car part ----------------------------------------------------------
    def run(self, image, speed: float = 0.0, steering: float = 0.0, throttle: float = 0.0):
        """(angle, throttle) for the car; (0, 0) when the server is unreachable or refuses."""
        try:
            out = self.predict(np.asarray(image, dtype=np.uint8),
                               {"speed": float(speed), "steering": float(steering), "throttle": float(throttle)})
        except ServerUnavailable:
            self.failures += 1
            return 0.0, 0.0
        if not out.get("ok"):
            self.failures += 1
            return 0.0, 0.0
        return out["steering"], out["throttle"]

    def shutdown(self) -> None:
        if self.sock is not None:
            self.sock.close(linger=0)
            self.sock = None
        self.ctx.term()


def drive_through_server(address: str, style: str, track_seed: int, steps: int, termination: str = "intervene",
                         seed: int = 0, mode: str = "model_drives", timeout_ms: int = 5000, **env_kwargs) -> dict:
    """Drive the built-in simulator with the server's commands, one request per step.

    The env is built from the server's ``info`` (the driver's camera shape and action
    mode), so a steering-only driver drives with the env's speed controller exactly as
    it does directly; the metrics are those of :func:`drivelab.eval.drive.drive`.
    """
    from ..eval.drive import drive

    conn = Connector(address, timeout_ms=timeout_ms, mode=mode)
    try:
        info = conn.info()
        if not info.get("ok"):
            raise RuntimeError(f"server {address}: {info.get('error')}")
        remote = ServerDriver(conn, info["driver"])
        metrics, _, _ = drive(remote, style, track_seed, steps, termination=termination, seed=seed, **env_kwargs)
        return {**metrics, "model_latency_ms_p50": float(np.median(remote.latency)), "reconnects": conn.reconnects}
    finally:
        conn.shutdown()


class ServerDriver:
    """The server's driver seen as a local one: each ``act`` is one predict request with the
    frame and the car's telemetry (speed, and the last command)."""

    obs_mode = ["camera", "proprio"]  # the frame, and the speed a car's telemetry reports
    uses_privileged = False

    def __init__(self, conn: Connector, driver_info: dict):
        self.conn = conn
        # a steering-only driver drives with the env's speed controller, as it does directly
        self.action_mode = "steer" if driver_info["action_mode"] in ("steer", "discrete") else "continuous"
        self.camera_shape = tuple(driver_info["camera_shape"])
        self.latency: list[float] = []
        self.steer = self.throttle = 0.0

    def reset(self, n: int) -> None:
        self.steer = self.throttle = 0.0

    def act(self, obs, state) -> np.ndarray:
        speed = float(obs["proprio"][0, 0])  # proprio: speed, steering angle, yaw rate, acceleration
        out = self.conn.predict(obs["camera"][0], {"speed": speed, "steering": self.steer, "throttle": self.throttle})
        if not out.get("ok"):
            raise RuntimeError(f"server {self.conn.address}: {out.get('error')}")
        self.steer, self.throttle = out["steering"], out["throttle"]
        self.latency.append(out["latency_ms"])
        return np.array([[self.steer] if self.action_mode == "steer" else [self.steer, self.throttle]],
                        dtype=np.float32)
