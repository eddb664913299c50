"""The projection, rays and camera against closed-form answers."""

import math

import numpy as np
import pytest

from drivelab.sim import camera as cam
from drivelab.sim import rays
from drivelab.sim.bank import TrackBank
from drivelab.sim.world import CTE, HEADING_ERROR, LAPS, PROGRESS, ARC_S, World


def _world(path, n=1, closed=True, **kw):
    w = World(n, TrackBank(4), **kw)
    w.reset(np.arange(n), [("waypoints", 0, {"path": str(path), "closed": closed})] * n)
    return w


@pytest.mark.parametrize("d", [-3.0, -1.0, 0.0, 0.7, 2.5])
@pytest.mark.parametrize("theta", [0.3, 1.7, 3.0, 5.5])
def test_circle_cte_and_progress(circle_csv, d, theta):
    """On a CCW circle of radius R, a car at radius R + d is d right of centre, at s = R*theta."""
    w = _world(circle_csv)
    r = 50.0 + d
    w.set_pose([0], r * math.cos(theta), r * math.sin(theta), theta + math.pi / 2)
    assert w.state[CTE, 0] == pytest.approx(d, abs=0.02)
    assert w.state[ARC_S, 0] == pytest.approx(50.0 * theta, abs=0.1)
    assert w.state[HEADING_ERROR, 0] == pytest.approx(0.0, abs=0.01)


def test_heading_error_sign(circle_csv):
    w = _world(circle_csv)
    w.set_pose([0], 50.0, 0.0, math.pi / 2 - 0.2)  # rotated clockwise: pointing right of the lane
    assert w.state[HEADING_ERROR, 0] == pytest.approx(0.2, abs=0.01)


@pytest.mark.parametrize("offset", [-2.0, 0.0, 1.5])
def test_rays_in_a_straight_corridor(tmp_path, offset):
    from conftest import write_csv

    path = write_csv(tmp_path / "corridor.csv", [(x, 0.0) for x in np.linspace(0, 300, 31)])
    w = _world(path, closed=False)  # closed, the line would turn back on itself at its ends
    # Heading +x, so "right" is -y: a car `offset` metres right of the centreline is at y = -offset.
    w.set_pose([0], 100.0, -offset, 0.0)
    half = w.track(0).half_width
    angles = np.radians([-90, -60, -30, -10, 0, 10, 30, 60, 90])
    got = rays.cast(w, angles, 50.0)[0] * 50.0
    want = []
    for a in angles:
        lat = math.sin(a)  # metres right per metre along the ray
        if abs(lat) < 1e-9:
            want.append(50.0)
        else:
            edge = half - offset if lat > 0 else half + offset
            want.append(min(edge / abs(lat), 50.0))
    assert got == pytest.approx(want, abs=0.05)


def test_pinhole_projection_of_the_edge_lines(straight_csv):
    """Level camera: a ground point at lateral X and depth Z lands at (cx + f X / Z, cy + f h / Z)."""
    w = _world(straight_csv, closed=False)
    w.set_pose([0], 100.0, 0.0, 0.0)
    spec = cam.CameraSpec(shape=(160, 320), pitch_deg=0.0, aa_cell=0.0)
    img = cam.render(w, spec)[0, 0].astype(int)
    h_img, w_img = spec.shape
    f = (w_img / 2) / math.tan(math.radians(spec.fov_deg) / 2)
    half = w.track(0).half_width
    white = cam.DEFAULT_PALETTE[cam.WHITE]
    asphalt = cam.DEFAULT_PALETTE[cam.ASPHALT]
    for v in (100, 115, 130):  # rows where both edge lines are in view
        z = f * spec.height / (v + 0.5 - h_img / 2)  # depth of this row's ground points
        for side in (-1, 1):
            x_line = side * (half - 0.275)  # centre of the 0.15 m edge line
            u = w_img / 2 + f * x_line / z - 0.5
            assert 0 <= u < w_img
            assert np.abs(img[v, int(round(u))] - white).max() < 2, (v, side)
            u_in = w_img / 2 + f * (x_line - side * 0.8) / z - 0.5
            assert np.abs(img[v, int(round(u_in))] - asphalt).max() < 2, (v, side)


def test_pitched_camera_row_of_the_horizon(straight_csv):
    w = _world(straight_csv, closed=False)
    w.set_pose([0], 100.0, 0.0, 0.0)
    spec = cam.CameraSpec(shape=(80, 80), aa_cell=0.0)
    img = cam.render(w, spec)[0, 0].astype(int)
    f = 40 / math.tan(math.radians(40))
    horizon = 40 - f * math.tan(math.radians(spec.pitch_deg))  # rows above it are sky
    sky_row = int(math.floor(horizon)) - 2
    ground_row = int(math.ceil(horizon)) + 2
    assert img[sky_row, 40, 2] > img[sky_row, 40, 1]  # blue sky
    assert img[ground_row, 0, 1] > img[ground_row, 0, 0]  # grass at the side
    # bottom-centre pixel is asphalt when centred
    assert np.abs(img[-1, 40] - cam.DEFAULT_PALETTE[cam.ASPHALT]).max() < 2


def test_antialiasing_blends_far_rows(straight_csv):
    w = _world(straight_csv, closed=False)
    w.set_pose([0], 100.0, 0.0, 0.0)
    aa = cam.render(w, cam.CameraSpec(shape=(64, 64)))[0, 0]
    rig = cam.rig(cam.CameraSpec(shape=(64, 64)))
    assert rig.counts.max() > 1 and rig.counts[-1] == 1  # far rows supersampled, near rows not
    far = int(np.flatnonzero(rig.counts > 1)[-1])
    palette = {tuple(c) for c in cam.DEFAULT_PALETTE.astype(np.uint8)}
    blended = [tuple(p) for p in aa[far] if tuple(p) not in palette]
    assert blended, "supersampled rows should contain blended colours at the lines"


def test_a_lap_counts_exactly_once(circle_csv):
    """Cross the start line forward, back up across it, cross again: one lap."""
    w = _world(circle_csv, termination="intervene")
    length = w.track(0).length
    w.set_pose([0], 50 * math.cos(-0.02), 50 * math.sin(-0.02), math.pi / 2 - 0.02)
    w.state[PROGRESS, 0] = length - 1.0  # as if nearly a lap had been driven
    for throttle in (1.0,) * 15 + (-1.0,) * 40 + (1.0,) * 40:
        w.step(np.zeros(1), np.array([throttle]))
    assert w.state[PROGRESS, 0] > length
    assert w.state[LAPS, 0] == 1


def _six_cars(tracks, start_s, turn):
    """Six cars on these tracks, off the lane centre and turned a little (camera tests)."""
    w = World(6, TrackBank(8), termination="intervene")
    w.reset(np.arange(6), tracks, start_s=np.array(start_s))
    w.set_pose(np.arange(6), w.state[0] + 0.4, w.state[1] - 0.3, w.state[2] + turn)
    return w


@pytest.mark.parametrize("style", ["road", "circuit"])
@pytest.mark.parametrize("shape", [(64, 64), (120, 160)])
def test_scanline_renderer_matches_the_ray_by_ray_reference(style, shape):
    w = _six_cars([(style, s) for s in (2000, 2001, 2002, 2003, 2004, 2005)], [30.0, 120.0, 250.0, 400.0, 75.0, 333.0],
                  turn=0.05)
    spec = cam.CameraSpec(shape=shape)
    fast = cam.render(w, spec, ("left", "center")).astype(int)
    ref = cam.render(w, spec, ("left", "center"), scanline=False).astype(int)
    diff = np.abs(fast - ref).max(axis=-1)
    assert (diff > 3).mean() < 0.002  # a few pixels right on a line's edge may flip
    assert np.mean(diff) < 0.2


@pytest.mark.parametrize("shape", [(64, 64), (240, 320)])
def test_walled_tracks_wall_fan_matches_tracing_every_sample(shape):
    """Walls are read from a fan of traced directions; the reference traces each sample.
    Cars on walled and open tracks share the world (the fan skips the open ones)."""
    w = _six_cars([("ninety", 2000), ("ninety", 2001), ("circuit", 2002), ("ninety", 2003), ("ninety", 2004),
                   ("road", 2005)], [30.0, 120.0, 250.0, 60.0, 75.0, 333.0], turn=0.15)
    spec = cam.CameraSpec(shape=shape)
    fast = cam.render(w, spec, ("left", "center")).astype(int)
    ref = cam.render(w, spec, ("left", "center"), scanline=False).astype(int)
    diff = np.abs(fast - ref).max(axis=-1)
    red_stripe = ref[..., 0] - ref[..., 1] > 60  # the walls' red stripes, shaded with distance
    assert red_stripe[[0, 1, 3, 4]].mean() > 0.02 and not red_stripe[[2, 5]].any()
    assert (diff > 8).mean() < 0.005  # a stripe's or a wall's edge may move by a fraction of a column
    assert np.mean(diff) < 0.3
