"""Track suites: named, versioned, fixed lists of evaluation episodes (CONTRACTS.md).

A suite fixes the tracks, the termination mode, the episode length, the target speed
and ``max_cte`` (the Eq. 1 normaliser behind MLHP); a driver fixes its own observation,
preprocessing and action mode. Learners train on ``<style>/train``, select on
``<style>/val`` and are reported on ``<style>/test`` and the seed suites; the test seeds
never appear in train or val (a test checks it). Bump a suite's ``version`` whenever
its episodes change, so results from different versions are never compared.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from ..sim.tracks import GENERATED_STYLES, TRACK_SETS, make_track

DEFAULT_MAX_CTE = {"road": 1.75, "circuit": 3.5, "ninety": 4.0}
TARGET_SPEED = 8.0
# Step caps for the "drive to the end" / "N laps" episodes: generous, the laps end them.
TEST_MAX_STEPS = {"road": 6000, "circuit": 12000, "ninety": 8000}


@dataclass(frozen=True)
class Episode:
    style: str
    track_seed: int
    termination: str  # "terminate" | "intervene"
    max_steps: int
    laps: int | None = None  # end after this many laps (closed tracks); None: run max_steps
    cte_limit: float | None = None  # |cte| beyond it is an event (end or intervention)
    max_cte: float = 1.75
    target_speed: float = TARGET_SPEED

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Suite:
    name: str
    version: int
    description: str
    episodes: tuple[Episode, ...]

    @property
    def n_episodes(self) -> int:
        return len(self.episodes)

    @property
    def track_seeds(self) -> list[int]:
        return [e.track_seed for e in self.episodes]


def _style_suites(style: str) -> list[Suite]:
    mc = DEFAULT_MAX_CTE[style]
    val = tuple(Episode(style, s, "terminate", 1200, max_cte=mc) for s in TRACK_SETS["val"])
    laps = None if style == "road" else 3
    test = tuple(Episode(style, s, "intervene", TEST_MAX_STEPS[style], laps=laps, max_cte=mc)
                 for s in TRACK_SETS["test"])
    road_or_laps = "to the road's end" if style == "road" else "3 laps"
    return [
        Suite(f"{style}/val", 1, f"{style} validation tracks, 20 episodes of 1,200 steps, terminate", val),
        Suite(f"{style}/test", 1, f"{style} test tracks, 20 episodes {road_or_laps}, intervene", test),
    ]


def _build() -> dict[str, Suite]:
    suites: list[Suite] = []
    for style in GENERATED_STYLES:
        suites += _style_suites(style)
    test = TRACK_SETS["test"]
    suites.append(Suite(
        "seed001", 1, "seed 001: road test tracks, 1,200 steps (60 s) at the target speed, "
        "terminate beyond 1.75 m of cte",
        tuple(Episode("road", s, "terminate", 1200, cte_limit=1.75, max_cte=1.75) for s in test)))
    suites.append(Suite(
        "seed002-laps", 1, "seed 002 Table 1: the first 5 circuit test tracks, 5 one-lap episodes each "
        "(back to the start every lap), intervene: 25 laps",
        tuple(Episode("circuit", s, "intervene", 4000, laps=1, max_cte=3.5)
              for s in list(test)[:5] for _ in range(5))))
    suites.append(Suite(
        "seed002-endurance", 1, "seed 002 Table 5: the first 2 circuit test tracks, 20 simulated minutes each, "
        "intervene",
        tuple(Episode("circuit", s, "intervene", 24000, max_cte=3.5) for s in list(test)[:2])))
    suites.append(Suite(
        "seed003", 1, "seed 003: ninety test tracks, 1 lap or 3,000 steps, terminate on wall contact",
        tuple(Episode("ninety", s, "terminate", 3000, laps=1, max_cte=4.0) for s in test)))
    return {s.name: s for s in suites}


SUITES = _build()


def get_suite(name: str) -> Suite:
    if name not in SUITES:
        raise ValueError(f"unknown suite {name!r}; known suites: {', '.join(SUITES)}")
    return SUITES[name]


def check_tracks(suite: Suite) -> None:
    """Build every track of a suite (raises TrackError naming the one that fails)."""
    for key in sorted({(e.style, e.track_seed) for e in suite.episodes}):
        make_track(*key)
