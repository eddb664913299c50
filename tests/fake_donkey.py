"""A protocol-faithful stand-in for the Donkey simulator (TCP JSON, the sim is the server).

It speaks what gym-donkeycar's simulator speaks: ``scene_selection_ready`` on connect,
``scene_names``, ``need_car_config`` then ``car_loaded``, ``telemetry`` with a base64
JPEG ``image``, ``speed``, ``cte``, ``hit`` and positions; it reads ``control``,
``cam_config``, ``car_config``, ``reset_car`` and ``exit_scene`` and insists, as the real
one does, that values are strings. The car is drivelab's own simulator (a circuit track),
one telemetry per control (lockstep), with a ``ping`` and two messages back to back now
and then, as the real simulator sends them.
"""

from __future__ import annotations

import base64
import io
import json
import socket
import threading

import numpy as np
from PIL import Image

from drivelab.envs.drive import DriveEnv

SCENES = ["generated_road", "generated_track", "warehouse"]


class FakeDonkeySim:
    def __init__(self, track_seed: int = 2001, stale_frames: int = 0):
        self.server = socket.socket()
        self.server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.server.bind(("127.0.0.1", 0))
        self.server.listen(1)
        self.port = self.server.getsockname()[1]
        self.track_seed = track_seed
        self.stale_frames = stale_frames  # frames at the default 120x160 sent before cam_config takes effect
        self.received: list[dict] = []
        self.errors: list[str] = []
        self.ctes: list[float] = []
        # the real simulator answers in real time: build (and on a fresh machine, compile) the
        # simulator's kernels now, not while the client waits on its 10 s timeout
        self.default = DriveEnv(style="circuit", obs_mode="camera", camera_shape=(120, 160),
                                action_mode="continuous", tracks=[track_seed])
        self.default.reset(seed=0)
        self.default.step(np.zeros(2, dtype=np.float32))
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _send(self, conn, *msgs) -> None:
        conn.sendall("".join(json.dumps(m) + ("" if k < len(msgs) - 1 else "\n") for k, m in enumerate(msgs)).encode())

    def _telemetry(self, env, info) -> dict:
        frame = env.core.observe()[0]
        buf = io.BytesIO()
        Image.fromarray(frame).save(buf, format="JPEG", quality=90)
        st = env.core.world.state
        self.ctes.append(float(info["cte"]))
        return {"msg_type": "telemetry", "image": base64.b64encode(buf.getvalue()).decode(),
                "steering_angle": 0.0, "throttle": 0.0, "speed": float(info["speed"]), "cte": float(info["cte"]),
                "hit": "none", "pos_x": float(st[0, 0]), "pos_y": 0.0, "pos_z": float(st[1, 0]), "time": 0.0}

    def _serve(self) -> None:
        conn, _ = self.server.accept()
        conn.settimeout(60)
        shape = (120, 160)
        env, info, sent = None, None, 0
        buf = ""
        try:
            self._send(conn, {"msg_type": "scene_selection_ready"})
            while True:
                while "\n" not in buf:
                    chunk = conn.recv(65536)
                    if not chunk:
                        return
                    buf += chunk.decode()
                line, buf = buf.split("\n", 1)
                msg = json.loads(line)
                self.received.append(msg)
                kind = msg.get("msg_type")
                bad = [k for k, v in msg.items() if k != "msg_type" and not isinstance(v, str)]
                if bad:
                    self.errors.append(f"{kind}: non-string values {bad}")
                if kind == "get_scene_names":
                    self._send(conn, {"msg_type": "scene_names", "scene_names": SCENES})
                elif kind == "load_scene":
                    self._send(conn, {"msg_type": "need_car_config"})
                elif kind == "car_config":
                    self._send(conn, {"msg_type": "car_loaded"})
                elif kind == "cam_config":
                    shape = (int(msg["img_h"]), int(msg["img_w"]))
                    env = DriveEnv(style="circuit", obs_mode="camera", camera_shape=shape, action_mode="continuous",
                                   tracks=[self.track_seed])
                    _, info = env.reset(seed=0)
                    if self.stale_frames:
                        _, stale_info = self.default.reset(seed=0)
                        self._send(conn, *[self._telemetry(self.default, stale_info)] * self.stale_frames)
                    self._send(conn, self._telemetry(env, info))
                elif kind == "control":
                    steer, thr, brake = float(msg["steering"]), float(msg["throttle"]), float(msg["brake"])
                    _, _, term, _, info = env.step(np.array([steer, thr - brake], dtype=np.float32))
                    sent += 1
                    tele = self._telemetry(env, info)
                    if sent % 50 == 0:  # the real sim interleaves pings, sometimes two objects in one write
                        self._send(conn, {"msg_type": "ping"}, tele)
                    else:
                        self._send(conn, tele)
                elif kind == "reset_car":
                    _, info = env.reset(seed=0)
                elif kind == "exit_scene":
                    self._send(conn, {"msg_type": "scene_selection_ready"})
                    return
        except OSError:  # the client went away: so does this simulator
            return
        finally:
            conn.close()
            self.server.close()
