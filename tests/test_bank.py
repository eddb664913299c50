import numpy as np

from drivelab.sim import raster as R
from drivelab.sim.bank import TrackBank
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
    bank = TrackBank(capacity=4)
    a = bank.slot("circuit", 1)
    b = bank.slot("circuit", 2)
    assert bank.builds == 2
    assert bank.slot("circuit", 1) == a and bank.builds == 2
    assert a != b


def test_lru_evicts_the_least_recently_used_track_not_in_use():
    bank = TrackBank(capacity=2)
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
