"""The three sets of a run - what it trains on, what selects its network, what it is
reported on - and the rule that the last never meets the first two.

Each set is a mapping ``style -> track seeds``; for recordings, the tracks the drives were
recorded on (the recording's ``drivelab_recording.json``). ``result.json`` lists them as
inclusive ranges (``{"road": [[0, 999]]}``: seeds 0 to 999), and :func:`check_disjoint`
refuses, before any work, a run whose reported suites drive a track it trained or selected
on, naming the seeds.

What a method uses, read from its config's fields:

- ``style``: the training tracks ``<style>/train`` (the generated methods draw from all of
  them); ``tracks``: a track set driven for training (DAgger's ``circuit/train``);
- ``data``: recordings - their tracks are training tracks, and the frames held out of them
  for the selection loss (``val_fraction``) come from the same drives;
- ``init``: the run a method starts from (DAgger's behavior-cloning run) - its sets count;
- ``selection`` (:class:`drivelab.learn.base.Selection`): the selection episodes' tracks;
- ``val_suite``: a suite the kept iteration is chosen on (DAgger).
"""

from __future__ import annotations

import json
from pathlib import Path

from .base import ConfigError

Sets = dict[str, set[int]]  # style -> track seeds


class OverlapError(ConfigError):
    """A reported suite drives tracks the run trained or selected on."""


def recording_tracks(path) -> Sets:
    """The tracks a recording was made on (empty where it does not say: an imported tub)."""
    from ..data.udacity import SIDECAR

    try:
        info = json.loads((Path(path) / SIDECAR).read_text())
    except (OSError, ValueError):
        return {}
    if not info.get("style") or not info.get("track_seeds"):
        return {}
    return {info["style"]: {int(s) for s in info["track_seeds"]}}


def _merge(*sets: Sets) -> Sets:
    out: Sets = {}
    for s in sets:
        for style, seeds in s.items():
            out.setdefault(style, set()).update(seeds)
    return out


def suite_tracks(name: str) -> Sets:
    from ..eval.suites import get_suite

    return _merge(*[{e.style: {e.track_seed}} for e in get_suite(name).episodes])


def learning_sets(config, recordings: dict[str, Sets] | None = None) -> dict[str, Sets]:
    """``{"train": ..., "selection": ...}`` of a config. ``recordings`` maps a data path to
    its tracks where the recording does not exist yet (a study's planned recordings)."""
    from ..sim.tracks import track_set

    recordings = recordings or {}
    train: Sets = {}
    selection: Sets = {}
    style = getattr(config, "style", None)
    if style is not None:
        train = {style: set(track_set(style, f"{style}/train"))}
    named = getattr(config, "tracks", None)
    if isinstance(named, str) and "/" in named:
        train = _merge(train, {named.split("/")[0]: set(track_set(named.split("/")[0], named))})
    init = getattr(config, "init", None)
    if isinstance(init, str):
        try:
            before = json.loads((Path(init) / "result.json").read_text()).get("tracks", {})
        except (OSError, ValueError):
            before = {}
        train = _merge(train, from_json(before.get("train", {})))
        selection = _merge(selection, from_json(before.get("selection", {})))
    data = getattr(config, "data", None) or []
    for d in [data] if isinstance(data, str) else data:
        tracks = recordings.get(str(d)) or recording_tracks(d)
        train = _merge(train, tracks)
        if getattr(config, "val_fraction", None):  # the selection frames are held out of the same drives
            selection = _merge(selection, tracks)
    sel = getattr(config, "selection", None)
    if sel is not None and style is not None:
        selection = _merge(selection, {style: set(sel.track_seeds(style))})
    if getattr(config, "val_suite", None) and getattr(config, "keep_best", True):
        selection = _merge(selection, suite_tracks(config.val_suite))
    return {"train": train, "selection": selection}


def ranges(seeds) -> list[list[int]]:
    """Sorted seeds as inclusive ranges: {0, 1, 2, 5} -> [[0, 2], [5, 5]]."""
    out: list[list[int]] = []
    for s in sorted(seeds):
        if out and s == out[-1][1] + 1:
            out[-1][1] = s
        else:
            out.append([s, s])
    return out


def as_json(sets: Sets) -> dict[str, list[list[int]]]:
    return {style: ranges(seeds) for style, seeds in sorted(sets.items())}


def from_json(data: dict) -> Sets:
    return {style: {s for a, b in spans for s in range(a, b + 1)} for style, spans in data.items()}


def run_sets(config, recordings: dict[str, Sets] | None = None) -> dict:
    """What result.json lists under ``tracks``: train, selection and each reported suite."""
    learned = learning_sets(config, recordings)
    report = {name: as_json(suite_tracks(name)) for name in config.eval_suites}
    if getattr(config, "test_data", None):
        report["test_data"] = as_json(test_recordings(config, recordings))
    return {"train": as_json(learned["train"]), "selection": as_json(learned["selection"]), "report": report}


def test_recordings(config, recordings: dict[str, Sets] | None = None) -> Sets:
    """The tracks of a config's ``test_data`` (the reported offline metrics)."""
    recordings = recordings or {}
    return _merge(*[recordings.get(str(d)) or recording_tracks(d) for d in getattr(config, "test_data", None) or []])


def check_disjoint(config, where: str = "config", recordings: dict[str, Sets] | None = None) -> None:
    """Refuse reported suites (and test recordings) that drive training or selection tracks,
    naming the seeds."""
    learned = learning_sets(config, recordings)
    reported = [(f"eval suite {name!r}", suite_tracks(name)) for name in config.eval_suites]
    if getattr(config, "test_data", None):
        reported.append(("test_data", test_recordings(config, recordings)))
    for name, tracks in reported:
        for style, seeds in tracks.items():
            for role in ("train", "selection"):
                common = seeds & learned[role].get(style, set())
                if common:
                    shown = ", ".join(map(str, sorted(common)[:8])) + (" ..." if len(common) > 8 else "")
                    raise OverlapError(
                        f"{where}: {name} drives {style} tracks the run uses for {role}: seeds {shown} "
                        f"({len(common)} of {len(seeds)}). Report on tracks the run never trained or selected on")
