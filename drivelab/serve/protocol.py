"""The predictor's wire format (ZeroMQ multipart), shared by the server and its clients.

A **predict** request is two frames: a JSON header and the raw frame bytes::

    {"type": "predict", "dtype": "uint8", "shape": [120, 160, 3],
     "state": {"steering": 0.0, "throttle": 0.3, "gear": 1, "speed": 2.1, "timestamp": 12.35},
     "mode": "model_drives", "car": "donkey-1"}
    <H * W * 3 bytes, row-major, RGB>

``car`` (optional, 1-64 printable characters) names the car: the server keeps the
driver's per-car state (frame memory, speed-controller integral) under that name, so a
client that reconnects - a new socket, a new ZeroMQ identity - keeps it. Without it the
state belongs to the connection.

``state`` is the car's: its speed (m/s) and the commands it is executing now, which in
the modes with an expert are the expert's (a human with a controller). The reply is
one JSON frame::

    {"ok": true, "steering": -0.12, "throttle": 0.31, "gear": 1, "mode": "model_drives",
     "source": {"steering": "model", "throttle": "controller"}, "latency_ms": 2.4}

or ``{"ok": false, "error": "..."}`` naming what was wrong with the request. An
**info** request (one frame, ``{"type": "info"}``) returns the driver's configuration
(camera shape, action mode, who gives throttle) and the server's settings.

Control modes (the RC-car thesis's §3.6): ``model_drives`` (the model steers and gives throttle,
or a PI controller holds the target speed for a steering-only model), ``model_steers``
(the model steers, the expert's throttle and gear pass through), ``expert`` (the
expert's commands pass through: the server only records), ``shared`` (steering and
throttle blended, ``share`` of the model's and the rest of the expert's).
"""

from __future__ import annotations

import json

import numpy as np

MODES = ("model_drives", "model_steers", "expert", "shared")
DTYPES = ("uint8",)
STATE_FIELDS = {"steering": 0.0, "throttle": 0.0, "gear": 1, "speed": 0.0, "timestamp": 0.0}


class ProtocolError(ValueError):
    """A request the server cannot answer; the message names the part at fault."""


def predict_request(frame: np.ndarray, state: dict | None = None, mode: str = "model_drives",
                    car: str | None = None) -> list[bytes]:
    """The two frames of a predict request for an (H, W, 3) uint8 frame."""
    frame = np.ascontiguousarray(frame)
    header = {"type": "predict", "dtype": str(frame.dtype), "shape": list(frame.shape),
              "state": {**STATE_FIELDS, **(state or {})}, "mode": mode, **({"car": car} if car else {})}
    return [json.dumps(header).encode(), frame.tobytes()]


def parse_request(parts: list[bytes]) -> tuple[dict, np.ndarray | None]:
    """(header, frame) of a request, or ProtocolError naming the problem."""
    if not parts:
        raise ProtocolError("empty message: expected a JSON header frame")
    try:
        header = json.loads(parts[0].decode("utf-8"))
    except RecursionError:
        raise ProtocolError("header frame nests too deeply to parse (a JSON header is one flat object)") from None
    except (UnicodeDecodeError, ValueError) as exc:
        raise ProtocolError(f"header frame is not JSON: {exc}") from None
    if not isinstance(header, dict):
        raise ProtocolError(f"header must be a JSON object, got {type(header).__name__}")
    car = header.get("car")
    if car is not None and not (isinstance(car, str) and 0 < len(car) <= 64 and car.isprintable()):
        raise ProtocolError(f"car {car!r:.80}: expected a name of 1-64 printable characters")
    kind = header.get("type", "predict")
    if kind == "info":
        return header, None
    if kind != "predict":
        raise ProtocolError(f"unknown request type {kind!r}; expected predict or info")
    if len(parts) != 2:
        raise ProtocolError(f"a predict request has 2 frames (header, image bytes), got {len(parts)}")
    mode = header.get("mode", "model_drives")
    if mode not in MODES:
        raise ProtocolError(f"unknown mode {mode!r}; expected one of {', '.join(MODES)}")
    dtype = header.get("dtype")
    if dtype not in DTYPES:
        raise ProtocolError(f"dtype {dtype!r}: frames must be {' or '.join(DTYPES)}")
    shape = header.get("shape")
    if (not isinstance(shape, list) or len(shape) != 3 or shape[2] != 3
            or not all(isinstance(s, int) and s > 0 for s in shape)):
        raise ProtocolError(f"shape {shape!r}: expected [H, W, 3] with positive whole numbers")
    expected = shape[0] * shape[1] * shape[2] * np.dtype(dtype).itemsize
    if len(parts[1]) != expected:
        raise ProtocolError(f"frame has {len(parts[1])} bytes, shape {shape} of {dtype} needs {expected} "
                            "(a truncated or wrong-size frame)")
    state = header.get("state", {})
    if not isinstance(state, dict):
        raise ProtocolError(f"state must be a JSON object, got {type(state).__name__}")
    full = dict(STATE_FIELDS)
    for key, value in state.items():
        if key in STATE_FIELDS:
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
                raise ProtocolError(f"state.{key} = {value!r}: expected a finite number")
            full[key] = value
    header = {**header, "mode": mode, "state": full}
    return header, np.frombuffer(parts[1], dtype=dtype).reshape(shape)


def require_camera_driver(driver, where: str) -> None:
    """Outside the built-in simulator a driver sees one camera and nothing else."""
    if getattr(driver, "obs_mode", None) != "camera" or len(getattr(driver, "cameras", ("center",))) != 1:
        raise ValueError(f"{where} serves drivers that see one camera and nothing else (a camera driver; "
                         f"this one observes {getattr(driver, 'obs_mode', None) or 'privileged state'!r})")


def reply(**fields) -> bytes:
    return json.dumps({"ok": True, **fields}).encode()


def error_reply(message: str) -> bytes:
    return json.dumps({"ok": False, "error": message}).encode()
