"""Driving data: recording round trips, Udacity and Donkey readers, bad input, combining."""

import csv
import json

import numpy as np
import pytest

from drivelab.data import DataError, read_dataset, read_datasets, read_tub, read_udacity
from drivelab.data.images import decode, encode
from drivelab.data.record import record
from drivelab.drivers import PurePursuit
from tests.conftest import cli


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    out = tmp_path_factory.mktemp("rec") / "circuit"
    summary = record(PurePursuit("continuous"), out, style="circuit", tracks="circuit/train", laps=2,
                     cameras=("left", "center", "right"), camera_shape=(80, 160), max_steps=120, recovery=True, seed=3)
    return out, summary


def _csv_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_record_writes_the_udacity_layout_and_reads_back_identically(recording):
    out, summary = recording
    rows = _csv_rows(out / "driving_log.csv")
    assert list(rows[0]) == ["center", "left", "right", "steering", "throttle", "brake", "speed"]
    assert len(rows) == summary["rows"] > 0 and summary["interventions"] == 0
    log = read_udacity(out)
    assert len(log) == len(rows) and log.cameras == ["center", "left", "right"]
    assert np.array_equal(log.steering, np.array([float(r["steering"]) for r in rows], np.float32))
    assert np.array_equal(log.speed, np.array([float(r["speed"]) for r in rows], np.float32))  # m/s, unconverted
    assert log.speed.max() <= 8.5 and log.speed.max() > 2.0
    for i in (0, len(log) - 1):
        for cam in ("left", "center", "right"):
            assert np.array_equal(decode(log.paths[cam][i]), decode(out / rows[i][cam]))
            assert decode(log.paths[cam][i]).shape == (80, 160, 3)
    assert set(np.unique(log.episode)) == {0, 1} and len(np.unique(log.drives)) == 2
    assert log.recovery.sum() == summary["recovery_rows"]
    assert (out / "drivelab.json").is_file()


def test_same_seed_same_dataset(recording, tmp_path):
    out, _ = recording
    again = tmp_path / "again"
    record(PurePursuit("continuous"), again, style="circuit", tracks="circuit/train", laps=2,
           cameras=("left", "center", "right"), camera_shape=(80, 160), max_steps=120, recovery=True, seed=3)
    assert (again / "driving_log.csv").read_text() == (out / "driving_log.csv").read_text()
    a, b = read_udacity(out), read_udacity(again)
    assert all(decode(p).tobytes() == decode(q).tobytes() for p, q in zip(a.paths["center"][:5], b.paths["center"][:5]))


def test_recording_refuses_to_overwrite(recording, tmp_path):
    out, _ = recording
    with pytest.raises(DataError, match="already holds a recording"):
        record(PurePursuit("continuous"), out, laps=1, max_steps=5)
    with pytest.raises(ValueError, match="continuous or steer driver, not 'discrete'"):
        record(PurePursuit("discrete"), tmp_path / "d", laps=1, max_steps=5)
    assert not (tmp_path / "d").exists()  # refused before anything was written


def test_an_interrupted_recording_is_a_readable_dataset(tmp_path):
    class Quits(PurePursuit):
        calls = 0

        def act(self, obs, state):
            self.calls += 1
            if self.calls > 25:
                raise KeyboardInterrupt
            return super().act(obs, state)

    out = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt):
        record(Quits("continuous"), out, laps=1, camera_shape=(40, 80), max_steps=100)
    log = read_udacity(out)
    assert len(log) == 25


def _sim_style_dataset(tmp_path, header=False):
    """What the Udacity simulator writes: no header, absolute Windows paths, speed in mph."""
    root = tmp_path / "udacity"
    (root / "IMG").mkdir(parents=True)
    img = np.full((160, 320, 3), 90, np.uint8)
    lines = ["center,left,right,steering,throttle,brake,speed"] if header else []
    for k in range(3):
        for cam in ("center", "left", "right"):
            (root / "IMG" / f"{cam}_2016_12_01_13_30_48_{k:03d}.jpg").write_bytes(encode(img))
        win = "C:\\Users\\me\\Desktop\\data\\IMG\\"
        lines.append(f"{win}center_2016_12_01_13_30_48_{k:03d}.jpg, {win}left_2016_12_01_13_30_48_{k:03d}.jpg, "
                     f"{win}right_2016_12_01_13_30_48_{k:03d}.jpg,{0.1 * k},0.5,0,{10.0 * k}")
    (root / "driving_log.csv").write_text("\n".join(lines) + "\n")
    return root


@pytest.mark.parametrize("header", [False, True])
def test_reads_the_real_simulators_files(tmp_path, header):
    log = read_udacity(_sim_style_dataset(tmp_path, header))
    assert len(log) == 3
    assert log.paths["left"][1].endswith("IMG/left_2016_12_01_13_30_48_001.jpg")
    assert np.allclose(log.speed, [0.0, 4.4704, 8.9408])  # mph -> m/s
    assert np.allclose(log.steering, [0.0, 0.1, 0.2])


def test_bad_rows_and_missing_images_are_named(tmp_path):
    root = _sim_style_dataset(tmp_path)
    csv_path = root / "driving_log.csv"
    lines = csv_path.read_text().splitlines()
    (root / "IMG" / "left_2016_12_01_13_30_48_001.jpg").unlink()
    lines.append("IMG/center_2016_12_01_13_30_48_000.jpg,,,notanumber,0,0,0")
    lines.append("IMG/center_2016_12_01_13_30_48_000.jpg,,")
    csv_path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DataError, match=r"driving_log.csv: row 2: left image .* not found"):
        read_udacity(root)
    log = read_udacity(root, skip_bad=True)
    assert len(log) == 2 and log.skipped == 3
    lines[1] = lines[1].replace("IMG\\left", "IMG\\center")
    csv_path.write_text("\n".join(lines[:4]) + "\n")
    with pytest.raises(DataError, match=r"row 4: steering 'notanumber' is not a number"):
        read_udacity(root)
    with pytest.raises(DataError, match="no driving_log.csv"):
        read_udacity(tmp_path / "nowhere")


def test_out_of_range_labels_and_undecodable_bytes_are_bad_rows(tmp_path):
    root = _sim_style_dataset(tmp_path)
    csv_path = root / "driving_log.csv"
    good = csv_path.read_bytes()
    csv_path.write_bytes(good + b"IMG/center_2016_12_01_13_30_48_000.jpg,,,1e9,0.5,0,0\n")
    with pytest.raises(DataError, match=r"row 4: steering 1000000000.0 is outside \[-1, 1\]"):
        read_udacity(root)
    log = read_udacity(root, skip_bad=True)
    assert len(log) == 3 and log.skipped == 1 and abs(log.steering).max() <= 1.0
    csv_path.write_bytes(good + b"IMG/center_2016_12_01_13_30_48_000.jpg,,,0.1,0.5,0,0 \xff\xfe\n")
    with pytest.raises(DataError, match=r"driving_log.csv: row 4: not UTF-8 text"):
        read_udacity(root)
    assert read_udacity(root, skip_bad=True).skipped == 1


def _tub(tmp_path, deleted=(1,)):
    root = tmp_path / "tub"
    (root / "images").mkdir(parents=True)
    records = []
    for i in range(4):
        name = f"{i}_cam_image_array_.jpg"
        (root / "images" / name).write_bytes(encode(np.full((120, 160, 3), 40 * i, np.uint8)))
        records.append({"cam/image_array": name, "user/angle": 0.25 * i - 0.5, "user/throttle": 0.3,
                        "user/mode": "user", "_index": i, "_timestamp_ms": 1000 + i, "_session_id": "s0"})
    (root / "catalog_0.catalog").write_text("".join(json.dumps(r) + "\n" for r in records))
    manifest = [["cam/image_array", "user/angle", "user/throttle", "user/mode"],
                ["image_array", "float", "float", "str"], {}, {"created_at": 0, "sessions": {}},
                {"paths": ["catalog_0.catalog"], "current_index": 4, "max_len": 1000, "deleted_indexes": list(deleted)}]
    (root / "manifest.json").write_text("\n".join(json.dumps(m) for m in manifest) + "\n")
    return root


def test_donkey_tub_import_skips_deleted_records(tmp_path):
    log = read_tub(_tub(tmp_path))
    assert len(log) == 3 and np.allclose(log.steering, [-0.5, 0.0, 0.25])
    assert decode(log.paths["center"][2]).shape == (120, 160, 3) and np.isnan(log.speed).all()
    assert read_dataset(_tub(tmp_path / "b", deleted=())).steering.shape == (4,)
    bad = _tub(tmp_path / "c")
    (bad / "images" / "2_cam_image_array_.jpg").unlink()
    with pytest.raises(DataError, match=r"catalog_0.catalog: line 3: image '2_cam_image_array_.jpg' not found"):
        read_tub(bad)
    assert len(read_tub(bad, skip_bad=True)) == 2
    nan = _tub(tmp_path / "d", deleted=())
    lines = (nan / "catalog_0.catalog").read_text().splitlines()
    lines[1] = lines[1].replace('"user/angle": -0.25', '"user/angle": NaN')
    (nan / "catalog_0.catalog").write_text("\n".join(lines) + "\n")
    with pytest.raises(DataError, match=r"catalog_0.catalog: line 2: steering nan is outside"):
        read_tub(nan)
    assert read_tub(nan, skip_bad=True).skipped == 1


@pytest.mark.parametrize("line, value, message", [
    (0, 7, r"line 1 \(inputs\) must be a list of names, got 7"),
    (4, {"paths": 3}, "line 5: paths must be a list of catalog file names, got 3"),
    (4, {"paths": ["catalog_0.catalog"], "deleted_indexes": {"a": 1}}, "line 5: deleted_indexes must be a list"),
])
def test_tub_manifests_with_numbers_where_lists_belong_are_named(tmp_path, line, value, message):
    root = _tub(tmp_path)
    parts = [json.loads(x) for x in (root / "manifest.json").read_text().splitlines()]
    parts[line] = value
    (root / "manifest.json").write_text("\n".join(json.dumps(m) for m in parts) + "\n")
    with pytest.raises(DataError, match="manifest.json: " + message):
        read_tub(root)
    root = _tub(tmp_path / "again")
    (root / "catalog_0.catalog").write_text("5\n")  # a record that is a number
    with pytest.raises(DataError, match="catalog_0.catalog: line 1: a record must be a JSON object, got int"):
        read_tub(root)


def test_several_recordings_combine(recording, tmp_path):
    out, _ = recording
    log = read_datasets([out, _tub(tmp_path)])
    assert len(np.unique(log.recording)) == 2 and len(np.unique(log.drives)) == 3
    assert log.sources[1].endswith("tub")
    with pytest.raises(DataError, match="neither a Udacity dataset"):
        read_dataset(tmp_path)


def test_cli_record_and_stats(tmp_path, recording):
    out, _ = recording
    proc = cli("data", "stats", str(out), "--out", str(tmp_path / "hist.png"), "--json")
    stats = json.loads(proc.stdout)
    assert stats["rows"] == len(read_udacity(out)) and stats["images"]["left"] == stats["rows"]
    assert stats["rows_after_balance"] >= stats["rows"] and (tmp_path / "hist.png").stat().st_size > 0
    bad = cli("data", "stats", str(tmp_path / "nothing"), check=False)
    assert bad.returncode == 2 and "neither a Udacity dataset" in bad.stderr
    rec = cli("record", "expert", "--out", str(tmp_path / "r"), "--style", "road", "--track-seed", "4",
              "--max-steps", "30", "--height", "40", "--width", "80", "--json")
    assert json.loads(rec.stdout)["rows"] == 30 and (tmp_path / "r" / "driving_log.csv").is_file()
    listed = cli("record", "expert", "--out", str(tmp_path / "l"), "--tracks", "459,206", "--laps", "2",
                 "--max-steps", "5", "--height", "40", "--width", "80", "--json")
    assert sorted(json.loads(listed.stdout)["track_seeds"]) == [206, 459]  # --tracks: a comma list of seeds


def test_record_gives_a_trained_driver_what_it_sees(tmp_path):
    from drivelab.drivers.policy import TorchDriver

    rays = TorchDriver({"name": "mlp", "sizes": [16, 8, 1]}, ["rays", "proprio"], "steer")
    summary = record(rays, tmp_path / "rays", style="road", tracks=[2000], camera_shape=(40, 80), max_steps=10)
    assert summary["rows"] == 10
    cam = TorchDriver({"name": "atari_cnn", "input_shape": [80, 80], "outputs": 1}, "camera", "steer",
                      camera_shape=(80, 80))
    with pytest.raises(ValueError, match="the driver sees 80x80 frames of cameras center: record with the same size"):
        record(cam, tmp_path / "cam", style="road", tracks=[2000], camera_shape=(160, 320), max_steps=10)
    assert not (tmp_path / "cam").exists()
