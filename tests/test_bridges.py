"""Bridges to external simulators: Donkey (TCP JSON) against a protocol-faithful stand-in,
Udacity (Socket.IO 4.x) with a client of the same versions."""

import base64
import io
import json
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from PIL import Image

from drivelab.drivers.policy import TorchDriver
from drivelab.drivers.preprocess import Preprocess
from drivelab.drivers.saved import save_driver
from drivelab.serve.donkey import DonkeyError, drive_donkey
from tests.fake_donkey import SCENES, FakeDonkeySim
from tests.test_serve import free_port


def camera_driver(shape=(120, 160)):
    import torch

    torch.manual_seed(0)
    return TorchDriver({"name": "pilotnet", "input_shape": [66, 200], "outputs": 1}, "camera", "steer",
                       camera_shape=shape, output="clip", preprocessing=Preprocess(70, 25, (66, 200)).to_dict())


def test_donkey_drive_speaks_the_protocol_and_reports_drive_metrics():
    sim = FakeDonkeySim()
    m = drive_donkey(camera_driver(), port=sim.port, scene="generated_track", steps=120, max_cte=3.5, log=lambda *_: None)
    sim.thread.join(timeout=60)
    kinds = [r["msg_type"] for r in sim.received]
    assert kinds[:5] == ["get_scene_names", "load_scene", "car_config", "cam_config", "control"]
    assert kinds[-1] == "exit_scene" and kinds.count("control") == 120
    assert sim.received[1]["scene_name"] == "generated_track"
    assert not sim.errors  # every value went as a string
    assert (int(sim.received[3]["img_h"]), int(sim.received[3]["img_w"])) == (120, 160)
    assert m["steps"] == 120 and m["distance"] > 10 and 0 <= m["mlhp"] <= 1
    assert m["mean_abs_cte"] == pytest.approx(np.mean(np.abs(sim.ctes[:120])), rel=1e-6)
    assert m["interventions"] == sum(r["msg_type"] == "reset_car" for r in sim.received)


def test_donkey_skips_frames_sent_before_cam_config_takes_effect():
    said = []
    sim = FakeDonkeySim(stale_frames=3)
    m = drive_donkey(camera_driver((60, 80)), port=sim.port, steps=5, log=said.append)
    assert m["steps"] == 5 and "skipped 3 telemetry frame(s) sent before cam_config took effect" in said
    sim = FakeDonkeySim(stale_frames=3)  # a simulator that keeps its size: the clear error, after the grace
    with pytest.raises(DonkeyError, match=r"telemetry frames are 120x160, the driver sees 60x80 \(the simulator "
                                          r"ignored cam_config for 0 s\)"):
        drive_donkey(camera_driver((60, 80)), port=sim.port, steps=5, resize_grace_s=0, log=lambda *_: None)


def test_donkey_errors_are_clear():
    port = free_port()
    with pytest.raises(DonkeyError, match=f"not running at 127.0.0.1:{port}"):
        drive_donkey(camera_driver(), port=port, retries=1, log=lambda *_: None)
    sim = FakeDonkeySim()
    with pytest.raises(DonkeyError, match="scene 'moon' is not in this simulator; it has: " + ", ".join(SCENES)):
        drive_donkey(camera_driver(), port=sim.port, scene="moon", log=lambda *_: None)
    with pytest.raises(ValueError, match="camera driver"):
        from drivelab.drivers.experts import PurePursuit

        drive_donkey(PurePursuit(), port=sim.port)


def test_donkey_cli_json(tmp_path):
    sim = FakeDonkeySim()
    path = save_driver(camera_driver(), tmp_path / "driver.pt")
    proc = subprocess.run([sys.executable, "-m", "drivelab.cli", "donkey", str(path), "--port", str(sim.port),
                           "--steps", "30", "--max-cte", "3.5", "--json"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["steps"] == 30 and data["scene"] == "generated_road" and "drivelab_version" in data


def _jpeg_b64(frame) -> str:
    buf = io.BytesIO()
    Image.fromarray(frame).save(buf, format="JPEG")
    return base64.b64encode(buf.getvalue()).decode()


def test_udacity_nan_speed_is_a_bad_message_and_each_connection_has_its_own_controller():
    from drivelab.serve.udacity import UdacityBridge

    said = []
    bridge = UdacityBridge(camera_driver((160, 320)), log=said.append)
    image = _jpeg_b64(np.full((160, 320, 3), 120, np.uint8))
    msg = lambda speed: {"steering_angle": "0", "throttle": "0", "speed": speed, "image": image}  # noqa: E731
    assert bridge.on_telemetry(msg("nan"), "a") == ("steer", {"steering_angle": "0", "throttle": "0"})
    assert "speed 'nan' is not a finite number" in said[-1]
    first = float(bridge.on_telemetry(msg("3.0"), "a")[1]["throttle"])
    assert np.isfinite(first) and first > 0  # the NaN never reached the controller
    bridge.on_telemetry(msg("3.0"), "a")
    bridge.connect("b")  # another simulator: its controller starts from zero
    assert float(bridge.on_telemetry(msg("3.0"), "b")[1]["throttle"]) == pytest.approx(first)


def test_udacity_bridge_answers_telemetry_like_drive_py(tmp_path):
    socketio = pytest.importorskip("socketio")
    assert socketio.__version__.startswith("4.")  # the simulator's protocol generation
    path = save_driver(camera_driver((160, 320)), tmp_path / "driver.pt")
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "drivelab.cli", "udacity", str(path), "--port", str(port)],
                            stderr=subprocess.PIPE, text=True)
    try:
        for line in proc.stderr:  # bounded: it says it is waiting, or exits
            if "waiting for the Udacity simulator" in line:
                break
        assert proc.poll() is None
        got, done = [], threading.Event()
        client = socketio.Client()
        client.on("steer", lambda d: (got.append(("steer", d)), done.set()))
        client.on("manual", lambda d: (got.append(("manual", d)), done.set()))
        client.connect(f"http://127.0.0.1:{port}")
        assert client.transport() == "websocket"
        frame = np.full((160, 320, 3), 120, np.uint8)
        frame[100:, :] = 60
        for data in ({"steering_angle": "0", "throttle": "0", "speed": "3.0", "image": _jpeg_b64(frame)}, None,
                     {"steering_angle": "0", "throttle": "0", "speed": "3.0", "image": "not-an-image"},
                     {"steering_angle": "0", "throttle": "0", "speed": "3.0",
                      "image": _jpeg_b64(np.zeros((80, 160, 3), np.uint8))}):
            done.clear()
            n = len(got)
            client.emit("telemetry", data)
            deadline = time.monotonic() + 60
            while len(got) <= n and time.monotonic() < deadline:
                done.wait(0.1)
        client.disconnect()
        events = [e for e, _ in got]
        assert events[0] == "steer"  # sent on connect: wheels straight, no throttle
        steer = got[1][1]
        assert isinstance(steer["steering_angle"], str) and isinstance(steer["throttle"], str)
        assert -1 <= float(steer["steering_angle"]) <= 1 and float(steer["throttle"]) > 0  # PI towards 9 mph
        assert events[2] == "manual"
        assert got[3][1] == {"steering_angle": "0", "throttle": "0"} and got[4][1] == got[3][1]  # bad ones: stop
    finally:
        proc.terminate()
        err = proc.communicate(timeout=60)[1]
    assert "bad telemetry" in err and "the driver sees 160x320" in err
