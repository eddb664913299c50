"""Driving the Donkey simulator (Unity "sdsandbox") over its TCP JSON protocol.

The simulator is the server (default port 9091) and speaks newline-separated JSON
messages with a ``msg_type``; values the client sends are strings. The handshake:
the simulator sends ``scene_selection_ready``; the client asks ``get_scene_names``
(answered by ``scene_names``) and sends ``load_scene``; the simulator answers
``car_loaded`` (or first ``need_car_config``, answered with ``car_config``). The
client then sends ``cam_config`` (the driver's frame size) and, for every
``telemetry`` message (a base64 JPEG ``image``, ``speed``, ``cte``, ``hit``,
positions...), one ``control {steering, throttle, brake}``. ``reset_car`` puts the car
back at the start; ``exit_scene`` ends. No gym-donkeycar (its PyPI release predates
the simulator being the server).

``drive_donkey`` plays the safety driver as ``drivelab drive`` does: when ``|cte|``
exceeds ``max_cte`` or the car hits something, it counts an intervention and resets
the car. It reports the metrics of :func:`drivelab.eval.drive.drive` that telemetry
allows (distance from positions, |cte|, MLHP with Eq. 1, interventions).
"""

from __future__ import annotations

import base64
import io
import json
import socket
import time

import numpy as np

from ..envs import actions as A
from ..eval.metrics import eq1
from ..drivers.speed import SpeedController
from .protocol import require_camera_driver

PORT = 9091


class DonkeyError(RuntimeError):
    """The simulator is not there, closed the connection, or answered out of protocol."""


class DonkeyClient:
    """One TCP connection to the simulator: send a dict, receive the next message."""

    def __init__(self, host: str = "127.0.0.1", port: int = PORT, timeout_s: float = 10.0, retries: int = 3,
                 wait_s: float = 1.0, log=print):
        self.host, self.port, self.timeout_s = host, port, timeout_s
        self.sock = None
        for attempt in range(retries + 1):
            try:
                self.sock = socket.create_connection((host, port), timeout=timeout_s)
                break
            except OSError as exc:
                if attempt == retries:
                    raise DonkeyError(f"the Donkey simulator is not running at {host}:{port} ({exc.strerror or exc}); "
                                      "start it (and its scene menu), or check --host and --port") from None
                log(f"no Donkey simulator at {host}:{port} yet; retrying ({attempt + 1}/{retries})")
                time.sleep(wait_s)
        self.buf = ""
        self.decoder = json.JSONDecoder()

    def send(self, msg_type: str, **fields) -> None:
        msg = {"msg_type": msg_type, **{k: str(v) for k, v in fields.items()}}
        try:
            self.sock.sendall((json.dumps(msg) + "\n").encode())
        except OSError as exc:
            raise DonkeyError(f"lost the Donkey simulator at {self.host}:{self.port} ({exc})") from None

    def recv(self) -> dict:
        """The next message. The simulator separates messages by newlines but may also
        send two objects back to back, so the buffer is decoded object by object."""
        while True:
            text = self.buf.lstrip()
            if text:
                try:
                    msg, end = self.decoder.raw_decode(text)
                    self.buf = text[end:]
                    if not isinstance(msg, dict) or "msg_type" not in msg:
                        raise DonkeyError(f"message without msg_type from the simulator: {str(msg)[:80]}")
                    return msg
                except json.JSONDecodeError:
                    if "\n" in text:  # a whole line that is not JSON: out of protocol
                        line, _, rest = text.partition("\n")
                        try:
                            json.loads(line)
                        except json.JSONDecodeError:
                            self.buf = rest
                            raise DonkeyError(f"not JSON from the simulator: {line[:80]!r}") from None
            try:
                chunk = self.sock.recv(1 << 16)
            except socket.timeout:
                raise DonkeyError(f"no message from the Donkey simulator in {self.timeout_s:.0f} s") from None
            if not chunk:
                raise DonkeyError(f"the Donkey simulator at {self.host}:{self.port} closed the connection")
            self.buf += chunk.decode("utf-8", errors="replace")

    def wait_for(self, *types: str) -> dict:
        """Skip other messages (pings, telemetry) until one of ``types`` arrives."""
        for _ in range(10_000):
            msg = self.recv()
            if msg["msg_type"] in types:
                return msg
        raise DonkeyError(f"the simulator never sent {' or '.join(types)}")

    def close(self) -> None:
        if self.sock is not None:
            try:
                self.sock.close()
            finally:
                self.sock = None


def decode_image(b64: str) -> np.ndarray:
    from PIL import Image

    try:
        return np.asarray(Image.open(io.BytesIO(base64.b64decode(b64))).convert("RGB"))
    except Exception as exc:  # noqa: BLE001 - any decoding failure is a bad telemetry image
        raise DonkeyError(f"telemetry image is not a base64 JPEG/PNG ({type(exc).__name__})") from None


def load_scene(client: DonkeyClient, scene: str, camera_shape, car_name: str = "drivelab") -> None:
    client.wait_for("scene_selection_ready")
    client.send("get_scene_names")
    names = client.wait_for("scene_names").get("scene_names", [])
    if names and scene not in names:
        raise DonkeyError(f"scene {scene!r} is not in this simulator; it has: {', '.join(names)}")
    client.send("load_scene", scene_name=scene)
    msg = client.wait_for("car_loaded", "need_car_config")
    if msg["msg_type"] == "need_car_config":
        client.send("car_config", body_style="donkey", body_r=255, body_g=72, body_b=0, car_name=car_name,
                    font_size=100)
        client.wait_for("car_loaded")
    h, w = camera_shape
    client.send("cam_config", img_w=w, img_h=h, img_d=3, img_enc="JPG", fov=0, fish_eye_x=0, fish_eye_y=0,
                offset_x=0, offset_y=0, offset_z=0, rot_x=0)


def drive_donkey(driver, host: str = "127.0.0.1", port: int = PORT, scene: str = "generated_road",
                 steps: int = 1200, max_cte: float = 8.0, target_speed: float = 2.0, reset_on_event: bool = True,
                 progress=None, log=print, timeout_s: float = 10.0, retries: int = 3,
                 resize_grace_s: float = 2.0) -> dict:
    """Drive ``steps`` telemetry frames of the Donkey simulator with a camera driver.

    A simulator streams frames at its default size until ``cam_config`` takes effect:
    frames of another size are skipped for ``resize_grace_s`` seconds (wall clock: the
    simulator runs in real time) from the first one, then they are an error."""
    require_camera_driver(driver, "the Donkey bridge")
    shape = tuple(driver.camera_shape)
    client = DonkeyClient(host, port, timeout_s=timeout_s, retries=retries, log=log)
    try:
        load_scene(client, scene, shape)
        driver.reset(1)
        speed_hold, prev_xz = SpeedController(target_speed), None
        abs_cte, eq1s, distance, interventions, hits, done = [], [], 0.0, 0, 0, 0
        first_wrong, skipped = None, 0
        while done < steps:
            msg = client.wait_for("telemetry")
            frame = decode_image(msg.get("image", ""))
            if frame.shape[:2] != shape:
                first_wrong = time.monotonic() if first_wrong is None else first_wrong
                if done == 0 and time.monotonic() - first_wrong < resize_grace_s:
                    skipped += 1  # still the default size: cam_config has not taken effect yet
                    continue
                raise DonkeyError(f"telemetry frames are {frame.shape[0]}x{frame.shape[1]}, the driver sees "
                                  f"{shape[0]}x{shape[1]} (the simulator ignored cam_config"
                                  f"{f' for {resize_grace_s:g} s' if done == 0 else ''})")
            if skipped and done == 0:
                log(f"skipped {skipped} telemetry frame(s) sent before cam_config took effect")
            speed, cte = float(msg.get("speed", 0.0)), float(msg.get("cte", 0.0))
            xz = np.array([float(msg.get("pos_x", 0.0)), float(msg.get("pos_z", 0.0))])
            if prev_xz is not None:
                distance += float(np.hypot(*(xz - prev_xz)))
            prev_xz = xz
            steer, throttle, _, _ = A.to_controls(driver.action_mode, driver.act(frame[None], None), 1, target_speed)
            # a steering-only driver: hold the target speed like the built-in simulator's controller
            thr = speed_hold.update(speed) if throttle is None else float(throttle[0])
            client.send("control", steering=f"{float(steer[0]):.4f}", throttle=f"{max(thr, 0.0):.4f}",
                        brake=f"{max(-thr, 0.0):.4f}")
            abs_cte.append(abs(cte))
            eq1s.append(float(eq1(cte, max_cte)))
            done += 1
            hit = str(msg.get("hit", "none")) not in ("none", "")
            hits += int(hit)
            if reset_on_event and (abs(cte) > max_cte or hit):
                interventions += 1
                client.send("reset_car")
                prev_xz, speed_hold = None, SpeedController(target_speed)
            if progress is not None:
                progress(1)
        client.send("exit_scene")
    finally:
        client.close()
    return {"scene": scene, "steps": done, "distance": distance, "mean_abs_cte": float(np.mean(abs_cte)),
            "mlhp": float(np.mean(eq1s)), "max_cte": max_cte, "laps": None, "interventions": interventions,
            "off_track": interventions, "hits": hits, "finished": False}
