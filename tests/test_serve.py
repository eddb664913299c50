"""The predictor server: a real `drivelab serve` process on 127.0.0.1, real ZeroMQ clients."""

import json
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

zmq = pytest.importorskip("zmq")

from drivelab.data.udacity import read_udacity  # noqa: E402
from drivelab.drivers.policy import TorchDriver  # noqa: E402
from drivelab.drivers.preprocess import Preprocess  # noqa: E402
from drivelab.drivers.saved import load_driver, save_driver  # noqa: E402
from drivelab.eval.drive import drive  # noqa: E402
from drivelab.serve.connector import Connector, ServerUnavailable, drive_through_server  # noqa: E402
from drivelab.serve.protocol import predict_request  # noqa: E402

SHAPE = (120, 160)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def driver_file(tmp_path_factory):
    """A PilotNet at 120x160 (Donkey's frames) with the BC preprocessing; untrained, so its
    steering is small and it drives about straight on (interventions keep it going)."""
    import torch

    torch.manual_seed(0)
    drv = TorchDriver({"name": "pilotnet", "input_shape": [66, 200], "outputs": 1}, "camera", "steer",
                      camera_shape=SHAPE, output="clip", preprocessing=Preprocess(70, 25, (66, 200), 90).to_dict())
    return save_driver(drv, tmp_path_factory.mktemp("drv") / "driver.pt")


class Server:
    """`drivelab serve` in a subprocess; waits until it says it is serving."""

    def __init__(self, driver, *extra, port=None):
        self.port = port or free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.proc = subprocess.Popen([sys.executable, "-m", "drivelab.cli", "serve", str(driver), "--bind",
                                      self.address, *extra], stderr=subprocess.PIPE, text=True)
        self.lines = []
        for line in self.proc.stderr:  # bounded: the process either says so or exits
            self.lines.append(line)
            if "serving on" in line:
                break
        assert self.proc.poll() is None, "".join(self.lines)

    def stop(self, sig=signal.SIGTERM) -> str:
        self.proc.send_signal(sig)
        rest = self.proc.communicate(timeout=60)[1]
        return "".join(self.lines) + rest


@pytest.fixture
def server(driver_file):
    srv = Server(driver_file)
    yield srv
    if srv.proc.poll() is None:
        srv.stop()


def raw_request(address, parts, timeout_ms=20000):
    ctx = zmq.Context.instance()
    s = ctx.socket(zmq.REQ)
    s.setsockopt(zmq.LINGER, 0)
    s.connect(address)
    try:
        s.send_multipart(parts)
        assert s.poll(timeout_ms), "no reply"
        return json.loads(s.recv())
    finally:
        s.close()


@pytest.mark.parametrize("steps", [300, pytest.param(1600, marks=pytest.mark.slow)])  # 1600: a whole lap
def test_driving_through_the_server_gives_the_same_metrics_as_driving_directly(server, driver_file, steps):
    remote = drive_through_server(server.address, "circuit", 2001, steps, timeout_ms=20000)
    direct, _, _ = drive(load_driver(driver_file), "circuit", 2001, steps)
    assert remote["laps"] >= (1 if steps == 1600 else 0)  # interventions keep the untrained model going
    for key in ("steps", "laps", "interventions", "off_track", "finished"):
        assert remote[key] == direct[key], key
    # in lockstep the transport adds no latency: the same numbers to float precision
    assert remote["distance"] == pytest.approx(direct["distance"], rel=1e-9)
    assert remote["mean_abs_cte"] == pytest.approx(direct["mean_abs_cte"], rel=1e-9)


def test_the_server_driven_car_reports_only_what_a_car_has(server, monkeypatch):
    """The connector sends the frame and the telemetry's speed (proprio), never the lane
    geometry only experts may read."""
    from drivelab.envs.drive import DriveCore

    def refused(self):
        raise AssertionError("the connector read the privileged projection")

    monkeypatch.setattr(DriveCore, "privileged", refused)
    remote = drive_through_server(server.address, "circuit", 2001, 20, timeout_ms=20000)
    assert remote["steps"] == 20


def test_bad_requests_get_errors_that_name_the_problem_and_serving_goes_on(server):
    frame = np.zeros((*SHAPE, 3), np.uint8)
    header, data = predict_request(frame)
    h = json.loads(header)
    bad = {
        "not JSON": ([b"{oops", data], "not JSON"),
        "unknown mode": ([json.dumps({**h, "mode": "autopilot"}).encode(), data], "unknown mode 'autopilot'"),
        "wrong dtype": ([json.dumps({**h, "dtype": "float32"}).encode(), data], "dtype 'float32'"),
        "truncated": ([header, data[:-7]], "truncated"),
        "wrong size": (predict_request(np.zeros((60, 80, 3), np.uint8)), "the driver sees 120x160"),
        "three frames": ([header, data, b"x"], "2 frames"),
        "bad state": ([json.dumps({**h, "state": {"speed": "fast"}}).encode(), data], "state.speed"),
        "unknown type": ([json.dumps({"type": "reboot"}).encode()], "unknown request type"),
        "nested 2,000 deep": ([b"[" * 2000 + b"]" * 2000, data], "nests too deeply"),  # 4 KB that once stopped it
        "bad car name": ([json.dumps({**h, "car": ""}).encode(), data], "car ''"),
    }
    for name, (parts, message) in bad.items():
        out = raw_request(server.address, parts)
        assert out["ok"] is False and message in out["error"], (name, out)
    good = raw_request(server.address, predict_request(frame, {"speed": 3.0}))
    assert good["ok"] and -1 <= good["steering"] <= 1 and good["source"]["throttle"] == "controller"
    info = raw_request(server.address, [json.dumps({"type": "info"}).encode()])
    assert info["driver"]["camera_shape"] == list(SHAPE) and "shared" in info["modes"]
    log = server.stop()
    assert log.count("bad request") == len(bad) and f"{len(bad) + 2} requests ({len(bad)} bad)" in log


def test_car_states_are_bounded_and_a_named_car_keeps_its_state_across_connections(driver_file):
    from drivelab.serve.server import Predictor

    now = [0.0]
    pred = Predictor(load_driver(driver_file), max_clients=3, idle_s=10.0, clock=lambda: now[0])
    frame = predict_request(np.zeros((*SHAPE, 3), np.uint8), {"speed": 2.0})
    named = predict_request(np.zeros((*SHAPE, 3), np.uint8), {"speed": 2.0}, car="rc-1")
    for k in range(50):  # fifty short-lived clients: at most three states at any time
        assert json.loads(pred.handle(f"id{k}".encode(), frame)[0])["ok"]
        assert len(pred.clients) <= 3
    assert pred.cars_seen == 50 and pred.evicted == 47
    pred.handle(b"first socket", named)
    state = pred.clients[("car", "rc-1")]
    integral = state["speed"].integral
    pred.handle(b"a retry's new socket", named)  # Lazy Pirate reconnects: same car, same state
    assert pred.clients[("car", "rc-1")] is state and state["speed"].integral != integral and state["frames"] == 2
    now[0] += 11.0  # idle beyond idle_s: dropped at the next request
    pred.handle(b"someone else", frame)
    assert ("car", "rc-1") not in pred.clients and len(pred.clients) == 1
    with pytest.raises(ValueError, match="max_clients"):
        Predictor(load_driver(driver_file), max_clients=0)


def test_control_modes(server):
    frame = np.full((*SHAPE, 3), 90, np.uint8)
    state = {"steering": 0.4, "throttle": 0.2, "speed": 8.0, "gear": 1}
    conn = Connector(server.address, timeout_ms=20000)
    try:
        model = conn.predict(frame, state, "model_drives")
        assert model["source"] == {"steering": "model", "throttle": "controller"}
        steers = conn.predict(frame, state, "model_steers")
        assert steers["steering"] == pytest.approx(model["model"]["steering"]) and steers["throttle"] == 0.2
        expert = conn.predict(frame, state, "expert")
        assert (expert["steering"], expert["throttle"]) == (0.4, 0.2)
        shared = conn.predict(frame, state, "shared")
        assert shared["steering"] == pytest.approx(0.5 * 0.4 + 0.5 * shared["model"]["steering"])
    finally:
        conn.shutdown()


def test_several_clients_and_a_client_that_dies_mid_request(server):
    # a client sends and vanishes before its reply (its context ends once the request is out):
    # the ROUTER's reply finds nobody and is dropped; nobody waits for it
    ctx = zmq.Context()
    dead = ctx.socket(zmq.REQ)
    dead.setsockopt(zmq.LINGER, 5000)  # closing flushes the request first
    dead.connect(server.address)
    dead.send_multipart(predict_request(np.zeros((*SHAPE, 3), np.uint8)))
    dead.close()
    ctx.term()
    results, errors = [], []

    def client(k):
        conn = Connector(server.address, timeout_ms=20000)
        try:
            rng = np.random.default_rng(k)
            for _ in range(15):
                out = conn.predict(rng.integers(0, 255, (*SHAPE, 3), dtype=np.uint8), {"speed": 5.0})
                results.append(out["ok"])
        except Exception as exc:  # noqa: BLE001 - reported below
            errors.append(repr(exc))
        finally:
            conn.shutdown()

    threads = [threading.Thread(target=client, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert not errors and len(results) == 60 and all(results)
    log = server.stop(signal.SIGINT)
    assert server.proc.returncode == 0 and "61 requests (0 bad) from 5 clients" in log


def test_lazy_pirate_recovers_when_the_server_comes_up(driver_file):
    port = free_port()
    conn = Connector(f"tcp://127.0.0.1:{port}", timeout_ms=150, retries=2)
    try:
        t0 = time.monotonic()
        with pytest.raises(ServerUnavailable, match="3 tries"):
            conn.predict(np.zeros((*SHAPE, 3), np.uint8))
        assert conn.reconnects == 3 and time.monotonic() - t0 < 30
        assert conn.run(np.zeros((*SHAPE, 3), np.uint8), speed=1.0) == (0.0, 0.0)  # a stop, not a hang
        assert conn.failures == 1
        srv = Server(driver_file, port=port)
        try:
            conn.timeout_ms = 20000
            angle, throttle = conn.run(np.zeros((*SHAPE, 3), np.uint8), speed=1.0)
            assert -1 <= angle <= 1 and throttle > 0  # the controller speeds the car up to 8 m/s
        finally:
            srv.stop()
    finally:
        conn.shutdown()


def test_recording_a_served_drive_gives_a_dataset(driver_file, tmp_path):
    out = tmp_path / "served"
    srv = Server(driver_file, "--record", str(out))
    conn = Connector(srv.address, timeout_ms=20000)
    try:
        for k in range(5):
            assert conn.predict(np.full((*SHAPE, 3), 40 * k, np.uint8), {"steering": 0.1 * k, "speed": 2.0},
                                "expert")["ok"]
    finally:
        conn.shutdown()
    srv.stop()
    log = read_udacity(out)
    assert len(log) == 5 and np.allclose(log.steering, [0.0, 0.1, 0.2, 0.3, 0.4])


def test_serve_refuses_a_driver_that_needs_privileged_state(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "drivelab.cli", "serve", "expert", "--bind",
                           f"tcp://127.0.0.1:{free_port()}"], capture_output=True, text=True)
    assert proc.returncode != 0 and "serves drivers that see one camera" in proc.stderr
