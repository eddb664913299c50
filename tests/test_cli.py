"""The drivelab command as a user runs it: a real subprocess, stdout and stderr apart."""

import json

import numpy as np
from conftest import cli


def test_drive_json_prints_one_object_and_nothing_else(tmp_path):
    video = tmp_path / "drive.mp4"
    proc = cli("drive", "expert", "--style", "circuit", "--track-seed", "2002", "--steps", "120",
               "--video", str(video), "--json", process=True)  # as a user runs it: imports print nothing either
    out = json.loads(proc.stdout)  # the whole of stdout is one JSON object
    for key in ("distance", "mean_abs_cte", "laps", "interventions", "off_track", "finished", "steps"):
        assert key in out
    assert out["steps"] == 120 and out["interventions"] == 0 and out["laps"] == 0
    assert out["distance"] > 30
    written = out["video"]
    assert written.endswith((".mp4", ".gif"))
    import imageio.v3 as iio

    frames = iio.imread(written)
    assert frames.shape[0] >= 100 and frames.shape[-1] == 3


def test_drive_table_and_road_laps_are_null(tmp_path):
    proc = cli("drive", "random", "--style", "road", "--steps", "50", "--termination", "terminate", "--json")
    out = json.loads(proc.stdout)
    assert out["laps"] is None
    proc = cli("drive", "stanley", "--style", "ninety", "--track-seed", "3", "--steps", "50")
    assert "interventions" in proc.stdout


def test_tracks_writes_a_picture(tmp_path):
    out = tmp_path / "track.png"
    cli("tracks", "--style", "ninety", "--track-seed", "4", "--out", str(out))
    import imageio.v3 as iio

    img = iio.imread(out)
    assert img.shape[0] > 300 and img.shape[1] > 300
    assert len(np.unique(img.reshape(-1, img.shape[-1]), axis=0)) > 10


def test_bad_input_gets_a_clear_error(tmp_path):
    proc = cli("drive", "pilot", "--style", "road", check=False)
    assert proc.returncode == 2 and "'pilot' is not a built-in driver" in proc.stderr and proc.stdout == ""
    proc = cli("drive", "expert", "--video", str(tmp_path / "drive.xyz"), "--steps", "5", check=False)
    assert proc.returncode == 2 and "--video" in proc.stderr and ".mp4 or .gif" in proc.stderr
    assert "Traceback" not in proc.stderr
    proc = cli("tracks", "--track-seed", "-1", "--out", str(tmp_path / "x.png"), check=False)
    assert proc.returncode == 2 and "--track-seed" in proc.stderr and "Traceback" not in proc.stderr
    proc = cli("record", "expert", "--out", str(tmp_path / "rec"), "--quality", "500", check=False)
    assert proc.returncode == 2 and "--quality" in proc.stderr and not (tmp_path / "rec").exists()
    proc = cli("record", "expert", "--out", str(tmp_path / "rec"), "--tracks", "459,x", check=False)
    assert proc.returncode == 2 and "--tracks '459,x'" in proc.stderr and not (tmp_path / "rec").exists()
    proc = cli("tracks", "--style", "moon", "--out", str(tmp_path / "x.png"), check=False)
    assert proc.returncode == 2 and "unknown track style 'moon'" in proc.stderr
    bad = tmp_path / "bad.csv"
    bad.write_text("0,0\n10,0\nten,5\n")
    proc = cli("tracks", "--style", "waypoints", "--waypoints", str(bad), "--out", str(tmp_path / "y.png"),
               check=False)
    assert proc.returncode == 2 and "line 3" in proc.stderr


def test_drive_a_user_track(tmp_path):
    import math

    th = np.linspace(0, 2 * math.pi, 60, endpoint=False)
    csv = tmp_path / "oval.csv"
    csv.write_text("x,y\n" + "\n".join(f"{80 * math.cos(t):.3f},{40 * math.sin(t):.3f}" for t in th) + "\n")
    proc = cli("drive", "expert", "--style", "waypoints", "--waypoints", str(csv), "--steps", "300", "--json",
               "--plot", str(tmp_path / "oval.png"))
    out = json.loads(proc.stdout)
    assert out["interventions"] == 0 and out["distance"] > 100 and out["laps"] == 0
    assert (tmp_path / "oval.png").stat().st_size > 10_000


def test_sweeps_with_no_key_or_a_repeated_value_are_refused_before_any_run(tmp_path):
    for sweep, message in (("=1,2", "name the setting before '='"), ("sigma=0.1,0.1", "sigma=0.1 is given twice")):
        proc = cli("train", "rs", "--preset", "rays", "--sweep", sweep, "--out", str(tmp_path / "s"), check=False)
        assert proc.returncode == 2 and message in proc.stderr, proc.stderr
    assert not (tmp_path / "s").exists()


def test_pictures_to_a_wrong_extension_or_an_unwritable_place_are_refused_before_the_work(tmp_path):
    blocker = tmp_path / "afile"
    blocker.write_text("")
    for verb, target, message in ((["tracks", "--out"], tmp_path / "t.txt", "write .png or .pdf"),
                                  (["drive", "expert", "--steps", "5", "--plot"], tmp_path / "t.svg", "write .png or .pdf"),
                                  (["tracks", "--out"], blocker / "t.png", "cannot write there"),
                                  (["drive", "expert", "--steps", "5", "--plot"], tmp_path, "is a folder")):
        proc = cli(*verb, str(target), check=False)
        assert proc.returncode == 2 and message in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    proc = cli("data", "stats", str(tmp_path / "nodata"), "--out", str(tmp_path / "h.jpeg"), check=False)
    assert proc.returncode == 2 and "--out" in proc.stderr and "write .png" in proc.stderr


def test_train_help_lists_the_presets_and_marks_out_required():
    import re

    def flat(text):  # rich's help box wraps the text in columns: read it as one line
        return re.sub(r"[\s│]+", " ", text)

    es = flat(cli("train", "es", "--help").stdout)
    assert "one of rays, seed001 (default rays)" in es and "required: the run directory" in es
    assert "no presets" in flat(cli("train", "bc", "--help").stdout)
