import numpy as np

from drivelab.sim import raster as R
from drivelab.sim.bank import TrackBank
from drivelab.sim.cache import RasterCache
from drivelab.sim.world import World


def _offset(bank, slot, x, y):
    tiles, maps, mf, mi, _ = bank.arrays()
    from numba import njit

    return _probe(tiles, maps, mf, mi, slot, x, y)


from numba import njit  # noqa: E402


@njit
def _probe(tiles, maps, mf, mi, slot, x, y):
    return R.sample(tiles, maps, mf, mi, slot, x, y)


def test_cached_track_is_an_index_swap():
    bank = TrackBank(capacity=4, cache=False)
    a = bank.slot("circuit", 1)
    b = bank.slot("circuit", 2)
    assert bank.builds == 2
    assert bank.slot("circuit", 1) == a and bank.builds == 2
    assert a != b


def test_lru_evicts_the_least_recently_used_track_not_in_use():
    bank = TrackBank(capacity=2, cache=False)
    a = bank.slot("circuit", 1)
    bank.slot("circuit", 2)
    bank.slot("circuit", 1)  # touch 1: 2 is now the oldest
    c = bank.slot("circuit", 3)
    assert len(bank) == 2 and bank.track(c).seed == 3
    assert bank.slot("circuit", 1) == a and bank.builds == 3  # 1 survived
    # in-use slots are never evicted: the bank grows instead
    d = bank.slot("circuit", 4, in_use=[a, c])
    assert d not in (a, c) and len(bank) == 3


def test_pool_compaction_keeps_every_track_intact():
    bank = TrackBank(capacity=3)
    slots = {}
    probes = {}
    for seed in range(12):  # forces evictions and pool compactions
        s = bank.slot("road", seed)
        tr = bank.track(s)
        p = tr.points[len(tr.points) // 3]
        slots[seed] = s
        probes[seed] = _probe(*bank.arrays()[:4], s, p[0], p[1])
    for seed in (9, 10, 11):
        s = bank.slot("road", seed)
        tr = bank.track(s)
        p = tr.points[len(tr.points) // 3]
        assert _probe(*bank.arrays()[:4], s, p[0], p[1]) == probes[seed]
        assert abs(probes[seed][0]) < 1e-3


def test_world_reset_on_known_track_builds_nothing():
    w = World(4)
    w.reset(np.arange(4), [("circuit", 5)] * 4)
    builds = w.bank.builds
    w.reset([1, 2], [("circuit", 5)] * 2)
    assert w.bank.builds == builds


def test_the_strip_raster_equals_the_brute_force_reference():
    from drivelab.sim.bank import RASTER_MARGIN
    from drivelab.sim.tracks import make_track

    for style, seed in [("road", 3), ("road", 2007), ("circuit", 11), ("ninety", 4), ("ninety", 2003)]:
        t = make_track(style, seed)
        band = t.half_width + RASTER_MARGIN
        fast = R.build_raster(t.points, t.ds, t.closed, band)
        ref = R.build_raster_reference(t.points, t.ds, t.closed, band)
        assert fast[:4] == ref[:4] and np.array_equal(fast[4], ref[4])
        assert np.array_equal(fast[5], ref[5], equal_nan=True), (style, seed)


def test_a_sharp_user_corner_is_covered_like_the_reference(tmp_path):
    from drivelab.sim.tracks import make_track

    csv = tmp_path / "square.csv"
    csv.write_text("0,0\n60,0\n60,60\n0,60\n")  # 90-degree corners, no rounding
    t = make_track("waypoints", 0, path=str(csv))
    fast = R.build_raster(t.points, t.ds, t.closed, t.half_width + 4.0)
    ref = R.build_raster_reference(t.points, t.ds, t.closed, t.half_width + 4.0)
    assert np.array_equal(fast[5], ref[5], equal_nan=True)


def test_disk_cache_serves_identical_tracks_and_rebuilds_corrupt_entries(tmp_path):
    first = TrackBank(capacity=4, cache=RasterCache(tmp_path))
    a = first.slot("road", 42)
    assert first.builds == 1 and len(list((tmp_path).rglob("road_42_*.bin"))) == 1
    second = TrackBank(capacity=4, cache=RasterCache(tmp_path))  # a fresh process, warm cache
    b = second.slot("road", 42)
    assert second.builds == 0 and second.cache.hits == 1
    for x, y in zip(first.arrays()[:2], second.arrays()[:2]):
        assert np.array_equal(x[:first.tiles.used] if x.ndim > 1 else x, y[:second.tiles.used] if y.ndim > 1 else y,
                              equal_nan=True)
    ta, tb = first.track(a), second.track(b)
    assert np.array_equal(ta.points, tb.points) and np.array_equal(ta.curvature, tb.curvature)
    assert (ta.start_s, ta.finish_s, ta.lanes, ta.key) == (tb.start_s, tb.finish_s, tb.lanes, tb.key)
    entry = next(tmp_path.rglob("road_42_*.bin"))
    data = bytearray(entry.read_bytes())
    data[len(data) // 2] ^= 0xFF  # one flipped byte
    entry.write_bytes(bytes(data))
    third = TrackBank(capacity=4, cache=RasterCache(tmp_path))
    third.slot("road", 42)
    assert third.builds == 1 and third.cache.rejected == 1  # rebuilt, not trusted
    entry.write_bytes(b"truncated")
    fourth = TrackBank(capacity=4, cache=RasterCache(tmp_path))
    fourth.slot("road", 42)
    assert fourth.builds == 1


def test_cache_folder_is_versioned_and_can_be_turned_off(tmp_path, monkeypatch):
    from drivelab.sim.raster import RASTER_VERSION
    from drivelab.sim.tracks import GENERATOR_VERSION

    monkeypatch.setenv("DRIVELAB_CACHE_DIR", str(tmp_path / "c"))
    assert RasterCache().root == tmp_path / "c" / f"tracks-v{GENERATOR_VERSION}-raster-v{RASTER_VERSION}"
    monkeypatch.setenv("DRIVELAB_CACHE_DIR", "off")
    bank = TrackBank(capacity=2)
    bank.slot("circuit", 1)
    assert bank.cache.root is None and bank.builds == 1


def test_processes_writing_the_same_entries_at_once(tmp_path):
    import subprocess
    import sys

    code = ("import sys; from drivelab.sim.bank import TrackBank; from drivelab.sim.cache import RasterCache\n"
            "b = TrackBank(8, cache=RasterCache(sys.argv[1]))\n"
            "[b.slot('circuit', s) for s in range(6)]\n")
    procs = [subprocess.Popen([sys.executable, "-c", code, str(tmp_path)]) for _ in range(3)]
    assert all(p.wait() == 0 for p in procs)
    bank = TrackBank(8, cache=RasterCache(tmp_path))
    for s in range(6):
        bank.slot("circuit", s)
    assert bank.builds == 0 and bank.cache.rejected == 0
    assert not list(tmp_path.rglob("*.tmp*"))


def test_filling_a_bank_with_tracks_like_its_first_never_copies_its_pools():
    """The pools are sized for a full bank at the first track (lazily mapped memory), so a
    fresh process meeting its track set pays for its tracks, not for repeated growth."""
    bank = TrackBank(capacity=8, cache=False)
    bank.slot("road", 0)
    pools = [(pool, pool.data) for pool in (bank.tiles, bank.maps, bank.lines)]
    for seed in range(1, 6):
        bank.slot("road", seed)
    assert all(pool.data is data for pool, data in pools)
