"""Track suites: named, versioned, fixed lists of evaluation episodes (docs/contracts.md).

A suite fixes the tracks, the termination mode, the episode length, the target speed
and ``max_cte`` (the Eq. 1 normaliser behind MLHP); a driver fixes its own observation,
preprocessing and action mode. Learners train on ``<style>/train``, select on
``<style>/val`` and are reported on ``<style>/test`` and the seed suites; the test seeds
never appear in train or val (a test checks it). Bump a suite's ``version`` whenever
its episodes change, so results from different versions are never compared; an older
version stays loadable as ``NAME@VERSION`` (``seed002-laps@1``) so old results still
name what they measured.

No suite repeats an episode: where a track is driven several times, each episode has
its own start perturbation (lateral offset and heading, drawn once from the suite's own
seed and stored in the episode), and under a realism profile its own noise (seeded per
episode by the evaluation seed).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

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
    start_offset: float = 0.0  # metres right of the lane centre
    start_heading: float = 0.0  # radians right of the lane direction
    realism: str = "none"  # the env's realism profile (drivelab.envs.realism)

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


def _perturbed(style: str, seeds, per_track: int, suite_seed: int, offset: float, heading_deg: float, **kw):
    """``per_track`` episodes per track, each with its own start offset and heading
    (uniform within +-offset metres and +-heading_deg degrees, from the suite's seed)."""
    rng = np.random.default_rng(suite_seed)
    return tuple(Episode(style, s, start_offset=round(float(rng.uniform(-offset, offset)), 3),
                         start_heading=round(float(np.radians(rng.uniform(-heading_deg, heading_deg))), 4), **kw)
                 for s in seeds for _ in range(per_track))


def _seed002(test: list[int], val: list[int]) -> list[Suite]:
    """The RC-car thesis's suites, version 2: the rc realism profile, a start perturbation per
    episode, and an intervention when the car leaves the track or stops. ``seed002-val``
    is the same on validation tracks: what DAgger keeps its best policy by."""
    rc = dict(termination="intervene", max_cte=2.7, realism="rc")
    return [
        Suite("seed002-val", 1, "the RC-car thesis validation: the first 5 circuit validation tracks, one lap each from a "
              "perturbed start, rc realism, intervene when the car leaves the track or stops: 5 laps",
              _perturbed("circuit", val[:5], 1, 2004, 0.5, 5.0, max_steps=4000, laps=1, **rc)),
        Suite("seed002-laps", 2, "the RC-car thesis's Tables 1-4: the first 5 circuit test tracks, 5 one-lap episodes "
              "each from a perturbed start (up to 0.5 m and 5 degrees), rc realism, intervene when the car leaves "
              "the track or stops: 25 laps",
              _perturbed("circuit", test[:5], 5, 2002, 0.5, 5.0, max_steps=4000, laps=1, **rc)),
        Suite("seed002-endurance", 2, "the RC-car thesis's Table 5: the first 2 circuit test tracks, 20 simulated minutes "
              "each from a perturbed start, rc realism, intervene when the car leaves the track or stops",
              _perturbed("circuit", test[:2], 1, 2003, 0.5, 5.0, max_steps=24000, **rc)),
    ]


def _legacy() -> dict[str, Suite]:
    """Earlier versions, loadable by ``NAME@VERSION``."""
    test = list(TRACK_SETS["test"])
    old = [
        Suite("seed002-laps", 1, "the RC-car thesis's Table 1 (version 1, repeats each track's lap 5 times): the first 5 "
              "circuit test tracks, 5 one-lap episodes each, intervene: 25 laps",
              tuple(Episode("circuit", s, "intervene", 4000, laps=1, max_cte=3.5) for s in test[:5] for _ in range(5))),
        Suite("seed002-endurance", 1, "the RC-car thesis's Table 5 (version 1, no realism): the first 2 circuit test "
              "tracks, 20 simulated minutes each, intervene",
              tuple(Episode("circuit", s, "intervene", 24000, max_cte=3.5) for s in test[:2])),
    ]
    return {f"{s.name}@{s.version}": s for s in old}


def _build() -> dict[str, Suite]:
    suites: list[Suite] = []
    for style in GENERATED_STYLES:
        suites += _style_suites(style)
    test = TRACK_SETS["test"]
    suites.append(Suite(
        "seed001", 1, "the neuroevolution study: road test tracks, 1,200 steps (60 s) at the target speed, "
        "terminate beyond 1.75 m of cte",
        tuple(Episode("road", s, "terminate", 1200, cte_limit=1.75, max_cte=1.75) for s in test)))
    suites += _seed002(list(test), list(TRACK_SETS["val"]))
    suites.append(Suite(
        "seed003", 1, "the NEAT driving paper: ninety test tracks, 1 lap or 3,000 steps, terminate on wall contact",
        tuple(Episode("ninety", s, "terminate", 3000, laps=1, max_cte=4.0) for s in test)))
    return {s.name: s for s in suites}


SUITES = _build()
LEGACY = _legacy()


def get_suite(name: str) -> Suite:
    """A suite by name (its latest version) or by ``NAME@VERSION``."""
    if name in SUITES:
        return SUITES[name]
    base, _, version = name.partition("@")
    if base in SUITES and version == str(SUITES[base].version):
        return SUITES[base]
    if name in LEGACY:
        return LEGACY[name]
    older = [k for k in LEGACY if k.startswith(base + "@")]
    raise ValueError(f"unknown suite {name!r}; known suites: {', '.join(SUITES)}"
                     + (f" (older versions: {', '.join(older)})" if older else ""))


def check_tracks(suite: Suite) -> None:
    """Build every track of a suite (raises TrackError naming the one that fails)."""
    from ..envs.realism import get_profile, track_params
    from ..sim.vehicle import VehicleParams
    for style, seed, realism in sorted({(e.style, e.track_seed, e.realism) for e in suite.episodes}):
        make_track(style, seed, **track_params(get_profile(realism), style, VehicleParams().half_width))
