"""The ``drive.py`` role for the Udacity self-driving-car simulator (the AGBC paper).

The simulator is a Socket.IO *client* of this server (port 4567). It emits
``telemetry`` with ``steering_angle`` (degrees, max 25), ``throttle``, ``speed`` (mph)
and ``image`` (a base64 JPEG, 160x320) as strings, and listens for ``steer``
(``steering_angle`` as a fraction of full lock in [-1, 1], ``throttle``, as strings)
and ``manual`` (sent when telemetry comes empty: the user drives). Throttle comes from
the driver where it has one, else from drive.py's PI speed controller (Kp 0.1,
Ki 0.002, target 9 mph).

The simulator's Socket.IO client is old: it works with python-socketio 4.x and
python-engineio 3.x only (the ``udacity`` extra pins them). No eventlet: the server runs
on aiohttp. python-socketio 4.x awaits ``asyncio.wait`` on bare coroutines, which
Python 3.11 refuses, so :class:`_Manager` emits with ``asyncio.gather`` instead.
"""

from __future__ import annotations

import asyncio
import math
import threading

from ..envs import actions as A
from .donkey import decode_image
from ..drivers.speed import SpeedController
from .protocol import require_camera_driver

PORT = 4567
MAX_MESSAGE_MB = 4  # aiohttp's default websocket message limit


class UdacityBridge:
    """Answers the simulator's telemetry with the driver's commands (one car)."""

    def __init__(self, driver, target_mph: float = 9.0, log=print):
        require_camera_driver(driver, "the Udacity bridge")
        self.driver = driver
        self.shape = tuple(driver.camera_shape)
        self.target_mph = float(target_mph)
        self.controllers: dict[str, SpeedController] = {}  # one per connection: a new drive starts afresh
        self.log = log
        self.frames = self.errors = self.manual = 0
        driver.reset(1)

    def connect(self, sid: str = "") -> None:
        """A simulator connected: its drive starts with a fresh controller and driver state."""
        # drive.py's PI controller: speed in mph, integral summed per frame, unclamped
        self.controllers[sid] = SpeedController(self.target_mph, kp=0.1, ki=0.002, dt=1.0, clamp=None)
        self.driver.reset(1)

    def disconnect(self, sid: str = "") -> None:
        self.controllers.pop(sid, None)

    def on_telemetry(self, data, sid: str = "") -> tuple[str, dict]:
        """(event, payload) to send back for one telemetry message of connection ``sid``."""
        if not data:
            self.manual += 1
            return "manual", {}
        try:
            frame = decode_image(data["image"])
            mph = float(data["speed"])
            if not math.isfinite(mph):  # one NaN would poison the controller's integral for good
                raise ValueError(f"speed {data['speed']!r} is not a finite number")
        except (KeyError, TypeError, ValueError, RuntimeError) as exc:
            self.errors += 1
            self.log(f"bad telemetry ({type(exc).__name__}: {exc}); answered with a stop")
            return "steer", {"steering_angle": "0", "throttle": "0"}
        if frame.shape[:2] != self.shape:
            self.errors += 1
            self.log(f"telemetry frames are {frame.shape[0]}x{frame.shape[1]}, the driver sees "
                     f"{self.shape[0]}x{self.shape[1]}; answered with a stop")
            return "steer", {"steering_angle": "0", "throttle": "0"}
        steer, throttle, _, _ = A.to_controls(self.driver.action_mode, self.driver.act(frame[None], None), 1, 0.0)
        if sid not in self.controllers:
            self.connect(sid)
        thr = self.controllers[sid].update(mph) if throttle is None else float(throttle[0])
        self.frames += 1
        return "steer", {"steering_angle": f"{float(steer[0]):.6f}", "throttle": f"{thr:.6f}"}


def _manager_class():
    import socketio

    class _Manager(socketio.AsyncManager):
        async def emit(self, event, data, namespace, room=None, skip_sid=None, callback=None, **kwargs):
            if namespace not in self.rooms or room not in self.rooms[namespace]:
                return
            skip = skip_sid if isinstance(skip_sid, list) else [skip_sid]
            await asyncio.gather(*[
                self.server._emit_internal(sid, event, data, namespace,
                                           None if callback is None else self._generate_ack_id(sid, namespace, callback))
                for sid in self.get_participants(namespace, room) if sid not in skip])

    return _Manager


def serve_udacity(bridge: UdacityBridge, host: str = "127.0.0.1", port: int = PORT,
                  stop: threading.Event | None = None, ready=None) -> dict:
    """Run the Socket.IO server until ``stop`` is set (or Ctrl-C)."""
    try:
        import socketio
        from aiohttp import web
    except ImportError:
        raise ValueError("the Udacity bridge needs the udacity extra: pip install 'drivelab[udacity]' "
                         "(python-socketio 4.x, python-engineio 3.x, aiohttp)") from None
    if not socketio.__version__.startswith("4."):
        raise ValueError(f"python-socketio {socketio.__version__}: the Udacity simulator's client speaks the old "
                         "protocol, install python-socketio 4.x and python-engineio 3.x (the udacity extra)")
    sio = socketio.AsyncServer(async_mode="aiohttp", client_manager=_manager_class()())
    app = web.Application()
    sio.attach(app)

    @sio.on("connect")
    async def connect(sid, environ):
        bridge.log("simulator connected")
        bridge.connect(sid)
        await sio.emit("steer", {"steering_angle": "0", "throttle": "0"}, room=sid)

    @sio.on("disconnect")
    async def disconnect(sid):
        bridge.disconnect(sid)
        # the transport ends a connection whose message exceeds its limit (about 4 MB) with no word of its own
        bridge.log(f"simulator disconnected after {bridge.frames} frames (a telemetry message over the "
                   f"transport's size limit, about {MAX_MESSAGE_MB} MB, also ends the connection)")

    @sio.on("telemetry")
    async def telemetry(sid, data=None):
        event, payload = bridge.on_telemetry(data, sid)
        await sio.emit(event, payload, room=sid)

    stop = stop or threading.Event()

    async def main():
        runner = web.AppRunner(app)
        await runner.setup()
        site = web.TCPSite(runner, host, port)
        try:
            await site.start()
        except OSError as exc:
            raise ValueError(f"cannot listen on {host}:{port}: {exc.strerror or exc}") from None
        bridge.log(f"waiting for the Udacity simulator on {host}:{port} (start it in autonomous mode)")
        if ready is not None:
            ready(port)
        try:
            while not stop.is_set():
                await asyncio.sleep(0.1)
        finally:
            await runner.cleanup()

    try:
        asyncio.run(main())
    except KeyboardInterrupt:
        pass
    return {"frames": bridge.frames, "bad_telemetry": bridge.errors, "manual": bridge.manual}
