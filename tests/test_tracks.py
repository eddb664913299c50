import math

import numpy as np
import pytest

from drivelab.sim.tracks import TRACK_SETS, TrackError, make_track, read_waypoints, self_clearance_ok


@pytest.mark.parametrize("style", ["road", "circuit", "ninety"])
def test_tracks_are_pure_functions_of_style_and_seed(style):
    a, b, c = make_track(style, 7), make_track(style, 7), make_track(style, 8)
    assert np.array_equal(a.points, b.points)
    assert a.points.shape != c.points.shape or not np.allclose(a.points, c.points)


@pytest.mark.parametrize("seed", list(range(10)) + list(range(2000, 2010)))
def test_road_scale_and_difficulty(seed):
    tr = make_track("road", seed)
    assert not tr.closed and tr.lanes == 2 and tr.lane_width == 3.5
    assert tr.finish_s - tr.start_s == pytest.approx(1000.0)
    assert tr.lane_center == pytest.approx(1.75)  # drive in the right lane
    k = np.abs(tr.curvature)
    assert 1 / k.max() >= 15.0 * 0.97  # curves down to 15 m radius, not tighter
    assert 1 / k.max() <= 25.0  # and some curve is genuinely tight
    assert (k > 1e-3).mean() >= 0.3  # at least 30 % curved
    assert self_clearance_ok(tr.points, tr.ds, False, 2 * tr.half_width + 2)


@pytest.mark.parametrize("seed", list(range(10)) + list(range(2000, 2010)))
def test_circuit_scale_and_difficulty(seed):
    tr = make_track("circuit", seed)
    assert tr.closed and tr.lanes == 1 and tr.lane_width == 7.0 and tr.lane_center == 0.0
    assert 400 - 1 <= tr.length <= 900 + 1
    assert 1 / np.abs(tr.curvature).max() >= 12.0 * 0.97


@pytest.mark.parametrize("seed", range(10))
def test_ninety_is_straights_and_right_angles_with_walls(seed):
    tr = make_track("ninety", seed)
    assert tr.closed and tr.walls and tr.half_width == 4.0
    h = np.unwrap(tr.heading)
    turned = abs(h[-1] - h[0] + (tr.heading[0] - tr.heading[-1] + np.pi) % (2 * np.pi) - np.pi)
    assert turned == pytest.approx(2 * math.pi, abs=0.05)  # one full loop
    straight = np.abs(tr.curvature) < 1e-6
    assert straight.mean() > 0.4
    # every bend turns by a multiple of 90 degrees
    bends = np.flatnonzero(np.diff(straight.astype(int)) == -1)
    ends = np.flatnonzero(np.diff(straight.astype(int)) == 1)
    for b in bends:
        e = ends[ends > b]
        if len(e):
            turn = abs(h[e[0] + 1] - h[b])
            assert turn / (math.pi / 2) == pytest.approx(round(turn / (math.pi / 2)), abs=0.05)


def test_track_sets_are_disjoint():
    sets = [set(v) for v in TRACK_SETS.values()]
    assert not (sets[0] & sets[1]) and not (sets[0] & sets[2]) and not (sets[1] & sets[2])


def test_unknown_style_is_a_clear_error():
    with pytest.raises(TrackError, match="unknown track style 'moon'"):
        make_track("moon", 0)


def test_waypoints_track(circle_csv):
    tr = make_track("waypoints", 0, path=str(circle_csv))
    assert tr.closed
    assert tr.length == pytest.approx(2 * math.pi * 50, rel=1e-3)


def test_malformed_waypoint_csv_names_the_line(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n0,0\n10,0\n10,abc\n0,10\n")
    with pytest.raises(TrackError, match=r"bad.csv, line 4"):
        read_waypoints(bad)
    short = tmp_path / "short.csv"
    short.write_text("0,0\n1,1\n")
    with pytest.raises(TrackError, match="at least 3 distinct waypoints"):
        read_waypoints(short)
    with pytest.raises(TrackError, match="not found"):
        read_waypoints(tmp_path / "missing.csv")
    same = tmp_path / "same.csv"
    same.write_text("5,5\n5,5\n5,5\n5,5\n")
    with pytest.raises(TrackError, match="same.csv: need at least 3 distinct waypoints, found 1"):
        make_track("waypoints", 0, path=str(same))
    far = tmp_path / "far.csv"
    far.write_text("0,0\n100,0\n1e9,50\n")
    with pytest.raises(TrackError, match="far.csv: the waypoints span 1,000,000,000 m; a track must fit in 20,000 m"):
        make_track("waypoints", 0, path=str(far))


def test_a_waypoint_path_bending_tighter_than_the_track_allows_is_refused(tmp_path):
    zigzag = tmp_path / "zigzag.csv"  # a 1.2 m hairpin on a 7 m track: its inner edge would fold over
    zigzag.write_text("x,y\n0,0\n40,0\n40,2.4\n0,2.4\n")
    with pytest.raises(TrackError, match=r"zigzag.csv: the path turns with a \d+\.\d m radius near .* a track 7 m "
                                         r"wide needs at least 3.5 m"):
        make_track("waypoints", 0, path=str(zigzag))
    make_track("waypoints", 0, path=str(zigzag), width=1.0)  # a narrow track may take it
