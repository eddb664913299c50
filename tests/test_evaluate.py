"""The evaluator, driver files, reports and the eval / compare commands."""

import json

import numpy as np
import pytest
import torch

from drivelab.drivers import PurePursuit, RandomDriver
from drivelab.drivers.policy import TorchDriver
from drivelab.drivers.saved import DriverFileError, load_driver, save_driver
from drivelab.envs.drive import DriveVectorEnv
from drivelab.eval.evaluate import evaluate
from drivelab.eval.suites import get_suite
from conftest import cli


@pytest.mark.parametrize("suite", ["road/test", "circuit/test", "ninety/test"])
def test_the_expert_needs_no_intervention_on_any_test_suite(suite):
    result = evaluate(PurePursuit(), get_suite(suite), keep_trajectories=False)
    s = result.summary
    assert s["interventions"] == 0 and s["autonomy"] == 1.0
    if suite == "road/test":
        assert s["finished_fraction"] == 1.0 and s["interventions_per_km"] == 0.0 and s["laps_mean"] is None
    else:
        assert s["laps_mean"] == 3.0 and s["interventions_per_lap"] == 0.0
    assert s["mlhp_mean"] > 0.9 and s["crash_rate"] is None


def test_evaluation_is_deterministic_and_rows_are_consistent():
    a = evaluate(RandomDriver("steer", seed=3), get_suite("seed001"), keep_trajectories=False)
    b = evaluate(RandomDriver("steer", seed=3), get_suite("seed001"), keep_trajectories=False)
    assert a.to_json() == b.to_json()
    rows = a.episodes
    assert len(rows) == 20 and all(r["eval"] == pytest.approx(r["distance"] * r["mlhp"]) for r in rows)
    assert a.summary["crash_rate"] == np.mean([r["crashed"] for r in rows]) > 0.5  # random steering leaves the road
    assert a.summary["mlhp_best"] == max(r["mlhp"] for r in rows)
    ref = evaluate(PurePursuit(), get_suite("seed001"), keep_trajectories=False)
    c = evaluate(RandomDriver("steer", seed=3), get_suite("seed001"), keep_trajectories=False, expert=ref)
    assert all(r["progress_vs_expert"] == pytest.approx(r["progress"] / e["progress"])
               for r, e in zip(c.episodes, ref.episodes))
    assert c.summary["progress_vs_expert"] < 0.5


def test_terminated_episodes_match_a_single_env():
    """Episode 0 of the batched evaluation equals the same car driven alone."""
    suite = get_suite("seed001")
    result = evaluate(PurePursuit("steer"), suite, seed=7, keep_trajectories=False)
    e = suite.episodes[0]
    env = DriveVectorEnv(1, style="road", obs_mode="state", action_mode="steer", termination="terminate",
                         cte_limit=e.cte_limit, tracks=[e.track_seed])
    obs, _ = env.reset(seed=7, options={"track_seed": e.track_seed})
    drv = PurePursuit("steer")
    for _ in range(e.max_steps):
        obs, r, te, tr, info = env.step(drv.act(obs, env.privileged()))
        if te[0]:
            break
    assert result.episodes[0]["distance"] == pytest.approx(info["distance"][0], abs=1e-9)


def _torch_driver():
    torch.manual_seed(0)
    return TorchDriver({"name": "mlp", "sizes": [12, 16, 1]}, obs_mode="rays", action_mode="steer")


def test_driver_file_round_trip_gives_identical_actions(tmp_path):
    drv = _torch_driver()
    path = save_driver(drv, tmp_path / "run" / "driver.pt")
    payload = torch.load(path, weights_only=True)
    assert payload["format"] == "drivelab-driver" and payload["version"] == 1 and payload["kind"] == "torch"
    again = load_driver(tmp_path / "run")  # a run directory is accepted too
    obs = np.random.default_rng(0).random((5, 12)).astype(np.float32)
    assert np.array_equal(drv.act(obs), again.act(obs))
    a = evaluate(drv, get_suite("road/val"), keep_trajectories=False)
    b = evaluate(again, get_suite("road/val"), keep_trajectories=False)
    assert a.summary == b.summary


def test_builtin_driver_files_and_names(tmp_path):
    assert isinstance(load_driver("expert"), PurePursuit)
    path = save_driver(load_driver("stanley"), tmp_path / "stanley.pt")
    assert type(load_driver(path)).__name__ == "Stanley"


def test_bad_driver_files_are_clear_errors(tmp_path):
    with pytest.raises(DriverFileError, match="no such driver file"):
        load_driver(tmp_path / "missing.pt")
    corrupt = tmp_path / "corrupt.pt"
    corrupt.write_bytes(b"not a torch file")
    with pytest.raises(DriverFileError, match="corrupt.pt: not a readable driver file"):
        load_driver(corrupt)
    other = tmp_path / "other.pt"
    torch.save({"format": "something-else"}, other)
    with pytest.raises(DriverFileError, match="not a drivelab driver file"):
        load_driver(other)
    future = tmp_path / "future.pt"
    torch.save({"format": "drivelab-driver", "version": 99, "kind": "torch", "config": {}, "state": {}}, future)
    with pytest.raises(DriverFileError, match="version 99"):
        load_driver(future)
    wrong = tmp_path / "wrong.pt"
    torch.save({"format": "drivelab-driver", "version": 1, "kind": "torch",
                "config": {"model": {"name": "mlp", "sizes": [12, 8, 1]}, "obs_mode": "rays", "action_mode": "steer"},
                "state": _torch_driver().state()}, wrong)
    with pytest.raises(DriverFileError, match="does not fit"):
        load_driver(wrong)
    nameless = tmp_path / "nameless.pt"
    torch.save({"format": "drivelab-driver", "version": 1, "kind": "builtin", "config": {}, "state": {}}, nameless)
    with pytest.raises(DriverFileError, match="needs config.name"):
        load_driver(nameless)
    pickled = tmp_path / "pickled.pt"
    torch.save({"format": "drivelab-driver", "version": 1, "kind": "torch", "config": {}, "state": RandomDriver},
               pickled)
    with pytest.raises(DriverFileError) as info:
        load_driver(pickled)
    assert "weights_only=False" not in str(info.value)  # torch's unsafe advice is not passed on


def test_lap_time_counts_completed_laps_only():
    from drivelab.eval.suites import Episode, Suite

    suite = Suite("one-and-a-bit", 1, "a lap and part of another", (Episode("circuit", 2001, "intervene", 2000),))
    row = evaluate(PurePursuit(), suite).episodes[0]
    assert row["laps"] == 1 and row["lap_steps"] < row["steps"]
    assert row["lap_time"] == pytest.approx(row["lap_steps"] * 0.05)


@pytest.mark.parametrize("suite,style,n_tracks", [
    ("seed003", "ninety", 20),  # 20 one-lap episodes, terminate: quick
    pytest.param("seed002-laps", "circuit", 5, marks=pytest.mark.slow),  # 25 laps, intervene
])
def test_eval_json_and_report_files(tmp_path, suite, style, n_tracks):
    out = tmp_path / "ev"
    videos = suite == "seed002-laps"  # re-driving whole laps with 240x560 frames takes a while: slow run only
    proc = cli("eval", "expert", "--suite", suite, "--out", str(out), "--json", *([] if videos else ["--no-videos"]))
    data = json.loads(proc.stdout)  # one object, nothing else on stdout
    for key in ("suite", "suite_version", "driver", "drivelab_version", "n_episodes", "episodes", "summary"):
        assert key in data
    n = get_suite(suite).n_episodes
    assert data["n_episodes"] == n and len(data["episodes"]) == n
    for key in ("mlhp_mean", "mlhp_best", "eval_mean", "eval_best", "distance_mean", "laps_mean",
                "finished_fraction", "interventions_per_lap", "interventions_per_km", "interventions_per_5min",
                "crash_rate", "autonomy"):
        assert key in data["summary"]
    assert 0 < data["summary"]["mlhp_mean"] <= 1  # fractions are fractions
    assert data["summary"]["interventions_per_km"] is None  # not defined on closed tracks
    assert data["summary"]["laps_mean"] == 1.0
    if suite == "seed002-laps":
        assert data["summary"]["interventions_per_lap"] == 0.0
    else:
        assert data["summary"]["crash_rate"] == 0.0 and data["summary"]["interventions_per_lap"] is None
    assert data["summary"]["progress_vs_expert"] == pytest.approx(1.0)  # the expert against itself
    assert {e["end"] for e in data["episodes"]} == {"laps done"}  # why each episode ended, on its track picture
    assert {"results.csv", "results.json", "table.md"} <= {p.name for p in out.iterdir()}
    assert "Avg. MLHP" in (out / "table.md").read_text()
    import imageio.v3 as iio

    assert len(list(out.glob(f"track_{style}_*.png"))) == n_tracks  # one per track
    png = iio.imread(out / f"track_{style}_2000.png")
    assert png.shape[0] > 400 and png.shape[1] > 500
    # the trajectory is drawn in the colour map where the car went: many non-map colours
    colours = {tuple(c) for c in png.reshape(-1, png.shape[-1])[:, :3]}
    assert len(colours) > 200
    written = [p for p in out.iterdir() if p.name.startswith(("best_episode", "worst_episode"))]
    assert len(written) == (2 if videos else 0) and all(p.stat().st_size > 10_000 for p in written)


def test_report_videos_of_the_best_and_worst_episode(tmp_path):
    import imageio.v3 as iio

    from drivelab.eval.report import write_report
    from drivelab.eval.suites import Episode, Suite

    suite = Suite("short", 1, "two short drives", (Episode("circuit", 2001, "intervene", 80),
                                                   Episode("circuit", 2004, "intervene", 60)))
    drv = PurePursuit()
    result = evaluate(drv, suite)
    written = write_report(result, tmp_path / "rep", driver=drv, videos=True)
    frames = iio.imread(written["best.mp4"])
    assert len(frames) == 81 and frames.shape[1:] == (240, 560, 3)  # the episode's steps and its first frame
    assert len(iio.imread(written["worst.mp4"])) == 61
    assert frames[40, 2:12, 2:80].mean() < frames[40, 2:12, 200:260].mean()  # the overlay's dark band


def test_a_long_episode_is_time_lapsed_into_at_most_the_video_frames():
    from drivelab.eval.drive import drive
    from drivelab.eval.evaluate import suite_env_kwargs
    from drivelab.eval.report import record_episode
    from drivelab.eval.suites import Episode, Suite

    suite = Suite("short", 1, "one drive", (Episode("circuit", 2001, "intervene", 83),))
    drv = PurePursuit()
    result = evaluate(drv, suite)
    frames = []
    record_episode(drv, result, 0, frames.append, max_frames=20)
    # every 5th of the 83 steps and the last: the whole drive in 1 + 17 frames
    assert len(frames) == 18
    _, every, _ = drive(drv, "circuit", 2001, 83, seed=result.seed, record=True, **suite_env_kwargs(suite))
    for k, frame in zip([0, 5, 10, 80, 83], [frames[0], frames[1], frames[2], frames[16], frames[17]]):
        assert np.array_equal(frame[21:], every[k][21:]), k  # below the text band (it says "x5")


def test_a_video_shows_the_drive_that_was_evaluated_whatever_the_driver(tmp_path):
    """A driver whose actions depend on its company (the random driver draws for every car
    from one generator) drives another episode alone: the video comes from the evaluation's
    own batch instead. For a driver that does not, both ways draw the same frames."""
    import imageio.v3 as iio

    from drivelab.drivers import builtin_driver
    from drivelab.eval.drive import DriveDiverged
    from drivelab.eval.report import record_episode, write_videos
    from drivelab.eval.suites import Episode, Suite

    suite = Suite("short", 1, "three drives", tuple(Episode("circuit", s, "intervene", n)
                                                    for s, n in ((2001, 83), (2004, 60), (2002, 70))))
    expert = PurePursuit()
    result = evaluate(expert, suite)
    alone, batched = [], []
    record_episode(expert, result, 1, alone.append, max_frames=20)
    evaluate(expert, suite, videos={1: (batched.append, 3)})  # 60 steps in 20 frames: every 3rd
    assert len(alone) == len(batched) == 21 and all(np.array_equal(a, b) for a, b in zip(alone, batched))

    random = builtin_driver("random")
    result = evaluate(random, suite, seed=3)
    with pytest.raises(DriveDiverged, match="left the one it retraces at step"):
        record_episode(random, result, 1, lambda frame: None)
    written = write_videos(random, result, tmp_path)
    best = int(np.argmax([r["eval"] for r in result.episodes]))
    assert len(iio.imread(written["best.mp4"])) == result.episodes[best]["steps"] + 1
    # the batch drawn again is the evaluated one: the same frames twice, and the same episode
    once, twice = [], []
    again = evaluate(random, suite, seed=3, videos={best: (once.append, 1)})
    evaluate(random, suite, seed=3, videos={best: (twice.append, 1)})
    assert again.episodes == result.episodes and all(np.array_equal(a, b) for a, b in zip(once, twice))
    # no positions to retrace (a report read back): the batch, once, for a best that is also the worst
    one = Suite("one", 1, "one drive", suite.episodes[1:2])
    written = write_videos(expert, evaluate(expert, one, keep_trajectories=False), tmp_path / "one")
    assert [len(iio.imread(written[k])) for k in ("best.mp4", "worst.mp4")] == [61, 61]


def test_a_video_drawn_from_the_evaluations_poses_is_the_drive_evaluated(tmp_path):
    """Drawn from the poses kept during the evaluation, without the driver, a video's frames
    are the ones drawn while the evaluation drove, for a driver whose actions depend on its
    company too (the random driver); write_videos then drives nothing."""
    import imageio.v3 as iio

    from drivelab.drivers import builtin_driver
    from drivelab.eval.report import draw_episode, write_videos
    from drivelab.eval.suites import Episode, Suite

    suite = Suite("short", 1, "three drives", tuple(Episode("circuit", s, "intervene", n)
                                                    for s, n in ((2001, 83), (2004, 60), (2002, 70))))
    for driver, seed in ((PurePursuit(), 0), (builtin_driver("random"), 3)):
        live = []
        result = evaluate(driver, suite, seed=seed, keep_poses=True, videos={1: (live.append, 3)})
        assert [len(p) for p in result.poses] == [r["steps"] + 1 for r in result.episodes]
        assert all(np.isfinite(p).all() for p in result.poses)
        drawn = []
        draw_episode(result, 1, drawn.append, max_frames=20)  # 60 steps in 20 frames: every 3rd
        assert len(drawn) == len(live) == 21 and all(np.array_equal(a, b) for a, b in zip(drawn, live))

    class Refuses:  # a driver asked to act again would fail the test
        def __getattr__(self, name):
            raise AssertionError(f"the driver was used again ({name})")

    written = write_videos(Refuses(), result, tmp_path)
    best = int(np.argmax([r["eval"] for r in result.episodes]))
    assert len(iio.imread(written["best.mp4"])) == result.episodes[best]["steps"] + 1


def test_a_video_is_whole_or_absent_and_a_gif_when_ffmpeg_cannot_run(tmp_path, monkeypatch):
    import imageio.v3 as iio
    import imageio_ffmpeg
    from PIL import Image, ImageDraw

    from drivelab.eval.video import VideoWriter, overlay, write_video

    frames = [np.full((31, 45, 3), 10 * k, np.uint8) for k in range(12)]  # odd sizes: cut to even for yuv420p
    assert iio.imread(write_video(frames, tmp_path / "a.mp4")).shape == (12, 30, 44, 3)
    with pytest.raises(RuntimeError, match="mid-drive"):
        with VideoWriter(tmp_path / "cut.mp4") as video:
            video.write(frames[0])
            raise RuntimeError("the driver failed mid-drive")
    assert list(tmp_path.glob("*cut*")) == []  # no half-written file, no temp left
    monkeypatch.setattr(imageio_ffmpeg, "get_ffmpeg_exe", lambda: (_ for _ in ()).throw(RuntimeError("no ffmpeg")))
    gif = write_video(frames, tmp_path / "b.mp4")
    assert gif == tmp_path / "b.gif" and len(iio.imread(gif, index=None)) == 12
    # the text band: the characters Pillow draws, copied from a cache
    text = "step 12 | 4.2 m/s | interventions: 0"
    band = overlay(np.full((40, 300, 3), 200, np.uint8), text)
    ref = Image.new("L", (300, 21))
    ImageDraw.Draw(ref).text((4, 3), text, fill=255)
    drawn = band[:21, :, 0].astype(int)
    inside = (band[:21, :, 0] != 200)  # the band's columns
    assert np.abs(drawn - np.asarray(ref, dtype=int))[inside].max() <= 64  # anti-aliased edges where glyphs meet


def test_compare_two_evaluations(tmp_path):
    for name in ("expert", "stanley"):
        result = evaluate(load_driver(name), get_suite("road/val"), name=name, keep_trajectories=False)
        (tmp_path / name).mkdir()
        (tmp_path / name / "results.json").write_text(json.dumps(result.to_json()))
    proc = cli("compare", str(tmp_path / "expert"), str(tmp_path / "stanley"), "--out", str(tmp_path / "cmp"))
    assert "expert" in proc.stdout and "stanley" in proc.stdout
    assert (tmp_path / "cmp" / "compare_mlhp_mean.png").stat().st_size > 5_000
    assert (tmp_path / "cmp" / "table.md").read_text().count("\n") == 4


def test_eval_bad_input(tmp_path):
    proc = cli("eval", "expert", "--suite", "nope", check=False)
    assert proc.returncode == 2 and "unknown suite 'nope'" in proc.stderr and proc.stdout == ""
    proc = cli("eval", str(tmp_path / "none.pt"), "--suite", "road/val", check=False)
    assert proc.returncode == 2 and "no such driver file" in proc.stderr
    proc = cli("compare", str(tmp_path / "nothing"), check=False)
    assert proc.returncode == 2 and "not found" in proc.stderr
    (tmp_path / "afile").write_text("keep me")
    proc = cli("eval", "expert", "--suite", "road/val", "--out", str(tmp_path / "afile"), check=False)
    assert proc.returncode == 2 and "is a file, not a folder" in proc.stderr  # before the suite runs
    assert (tmp_path / "afile").read_text() == "keep me"


def test_track_picture_draws_the_trajectory_where_the_car_went(tmp_path):
    import imageio.v3 as iio

    from drivelab.eval.track_picture import plot_track
    from drivelab.sim.bank import TrackBank
    from drivelab.sim.topdown import MAP_GRASS, MAP_ROAD

    result = evaluate(PurePursuit(), get_suite("seed003"))
    xyc = result.trajectories[0]["xy_cte"]
    bank = TrackBank(2)
    pixels = []
    path = plot_track(bank, bank.slot("ninety", 2000), tmp_path / "t.png", trajectory=xyc[:, :2],
                      cte=xyc[:, 2], pixels_out=pixels)
    img = iio.imread(path)[..., :3].astype(int)
    assert img.shape[0] >= 450 and img.shape[1] >= 800  # the axes fit the track
    rows, cols = np.array(pixels)[::25].T
    on_path = img[rows, cols]
    background = np.array([MAP_ROAD, MAP_GRASS])
    differs = np.abs(on_path[:, None, :] - background[None]).max(axis=-1).min(axis=1) > 30
    assert differs.mean() > 0.9  # the coloured trajectory covers the map where the car drove
    # and away from the track the picture is plain map
    assert np.abs(img[img.shape[0] // 2, 5:40] - img[img.shape[0] // 2, 5]).max() < 5


def test_track_picture_of_a_wide_road_keeps_the_drive_in_view(tmp_path):
    # road 2007 is five times wider than tall: the legend and the close-up must not hide the drive
    import imageio.v3 as iio
    from matplotlib import colormaps

    from drivelab.eval.track_picture import plot_track
    from drivelab.sim.bank import TrackBank

    bank = TrackBank(2)
    slot = bank.slot("road", 2007)
    drive = bank.track(slot).lane_centre_points()[:300]  # the first 150 m, from the start
    pixels = []
    path = plot_track(bank, slot, tmp_path / "wide.png", trajectory=drive, cte=np.full(len(drive), 0.2),
                      pixels_out=pixels)
    img = iio.imread(path)[..., :3].astype(int)
    rows, cols = np.array(pixels).T
    expected = np.array(colormaps["plasma"](0.2 / 0.5)[:3]) * 255  # |cte| 0.2 on the 0-0.5 colour bar
    shown = np.abs(img[rows, cols] - expected).max(axis=1) < 40
    assert shown.mean() > 0.9


@pytest.mark.parametrize("verb", [["eval", "expert", "--suite", "road/val"], ["drive", "expert", "--steps", "5"],
                                  ["train", "es", "--preset", "rays", "--out", "NEVER"]])
def test_a_seed_out_of_range_is_refused_before_any_work(verb, tmp_path):
    verb = [str(tmp_path / "never") if v == "NEVER" else v for v in verb]
    for seed in ("-1", str(2**64)):
        proc = cli(*verb, "--seed", seed, check=False)
        assert proc.returncode == 2 and "seed" in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    assert not (tmp_path / "never").exists()


def test_eval_out_refuses_another_drivers_report_and_replaces_its_own(tmp_path):
    out = tmp_path / "ev"
    cli("eval", "expert", "--suite", "seed002-val", "--out", str(out), "--no-videos")
    (out / "best_episode.mp4").write_bytes(b"an earlier report's video")
    other = cli("eval", "stanley", "--suite", "seed002-val", "--out", str(out), check=False)
    assert other.returncode == 2 and "holds the evaluation of expert on seed002-val" in other.stderr
    assert (out / "results.json").is_file()  # nothing of it was touched
    (out / "in_flight.pkl").write_bytes(b"not a checkpoint")  # unreadable: ignored, driven from the start
    again = json.loads(cli("eval", "expert", "--suite", "seed002-val", "--out", str(out), "--no-videos",
                           "--json").stdout)
    assert again["driver_fingerprint"] and not (out / "best_episode.mp4").exists()  # its own stale video went
    assert not (out / "in_flight.pkl").exists()  # the folder's checkpoint was the drive's: gone when it is done


def test_an_episode_says_why_it_ended():
    from drivelab.eval.evaluate import end_reason
    from drivelab.eval.suites import Episode

    lap = Episode("circuit", 1000, "terminate", 1200, laps=1)
    assert end_reason(lap, 800, 1, False, False) == "laps done"
    assert end_reason(lap, 300, 0, False, True) == "crash"
    assert end_reason(lap, 300, 0, False, False) == "off track"
    assert end_reason(lap, 1200, 0, False, False) == "time limit"
    assert end_reason(Episode("road", 2000, "intervene", 6000), 2500, None, True, False) == "finished"


def test_a_track_picture_is_a_png_or_a_pdf(tmp_path):
    from drivelab.eval.track_picture import plot_track
    from drivelab.sim.bank import TrackBank

    bank = TrackBank(1)
    slot = bank.slot("circuit", 3)
    assert plot_track(bank, slot, tmp_path / "t.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert plot_track(bank, slot, tmp_path / "t.pdf").read_bytes()[:5] == b"%PDF-"
    with pytest.raises(ValueError, match=r"t.svg: a track picture is written as .png or .pdf"):
        plot_track(bank, slot, tmp_path / "t.svg")
    assert not (tmp_path / "t.svg").exists()


class _Cut(Exception):
    """The end of a working session, as the evaluation sees it."""


@pytest.mark.parametrize("kind", ["camera CNN with frame memory", "random"])
def test_an_evaluation_cut_off_resumes_from_its_checkpoint_to_the_uninterrupted_numbers(tmp_path, kind):
    """The drive in flight (the World, the driver's per-car state and its generator, the
    metrics, trajectories and poses so far) is pickled; resumed, it ends where an
    uninterrupted evaluation ends, and the checkpoint is gone."""
    from drivelab.drivers import builtin_driver
    from drivelab.eval.suites import Episode, Suite

    def make():
        if kind == "random":
            return builtin_driver("random")
        torch.manual_seed(0)
        return TorchDriver({"name": "atari_cnn", "input_shape": [40, 40], "channels": 12}, obs_mode="camera",
                           action_mode="discrete", camera_shape=(40, 40), memory=(4, 1))

    suite = Suite("short", 1, "three drives", tuple(Episode("circuit", s, "intervene", n)
                                                    for s, n in ((2001, 83), (2004, 60), (2002, 70))))
    whole = evaluate(make(), suite, seed=3, keep_poses=True)
    ck = tmp_path / "eval" / "in_flight.pkl"
    done = [0]

    def cut_at_50(k):
        done[0] += k
        if done[0] == 50:
            raise _Cut

    def cut():
        done[0] = 0
        with pytest.raises(_Cut):
            evaluate(make(), suite, seed=3, keep_poses=True, checkpoint=ck, checkpoint_every_s=0, progress=cut_at_50)
        assert ck.is_file()

    cut()
    seen = []
    again = evaluate(make(), suite, seed=3, keep_poses=True, checkpoint=ck, progress=seen.append)
    assert seen[0] == 49 and sum(seen) == max(r["steps"] for r in whole.episodes)  # on from the last save
    assert again.to_json() == whole.to_json() and not ck.exists()
    assert all(np.array_equal(a, b, equal_nan=True) for a, b in zip(again.poses, whole.poses))
    assert all(np.array_equal(a["xy_cte"], b["xy_cte"]) for a, b in zip(again.trajectories, whole.trajectories))
    cut()  # another seed's evaluation is another drive: it ignores the checkpoint, then replaces it
    other = evaluate(make(), suite, seed=4, keep_poses=True, checkpoint=ck)
    assert other.to_json() == evaluate(make(), suite, seed=4, keep_poses=True).to_json() and not ck.exists()
