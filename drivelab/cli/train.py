"""``drivelab train METHOD``: one command per method of the registry, built from its config.

Every command has the options below plus one per config field marked as a flag
(``learn.settings``: its help is the field's description), ``--set KEY=VALUE`` for any
other setting, and
``--sweep KEY=a,b,c`` for one run per value. The command turns options into a config
(``learn.make_config``), calls ``learn.run``, shows progress and prints the result.
"""

from __future__ import annotations

import copy
import inspect
import types
import typing
from pathlib import Path
from typing import Optional

import typer
import yaml

from .. import learn
from ..learn import settings
from ..learn.settings import Flag
from .common import emit_json, err, fail, print_table, split_csv, summary_rows

app = typer.Typer(help="Train a driver: drivelab train METHOD [--options] --out RUN_DIR.", no_args_is_help=True)

def set_path(tree: dict, path: str, value) -> None:
    """``set_path(d, "es.lr", 0.1)`` -> ``d["es"]["lr"] = 0.1``."""
    *parents, leaf = path.split(".")
    for key in parents:
        tree = tree.setdefault(key, {})
    tree[leaf] = value


def parse_assignment(text: str, option: str) -> tuple[str, str]:
    key, eq, value = text.partition("=")
    if not eq or not key.strip():
        fail(f"{option} {text!r}: expected KEY=VALUE, e.g. {option} es.lr=0.05")
    return key.strip(), value


def _without_none(annotation):
    """``X | None`` -> ``X``; a union of several kinds -> ``str`` (the config parses it)."""
    if typing.get_origin(annotation) not in (typing.Union, types.UnionType):
        return annotation
    kinds = [a for a in typing.get_args(annotation) if a is not type(None)]
    return kinds[0] if len(kinds) == 1 else str


def _option_type(flag: Flag):
    """The CLI type of a flag: lists as a comma list (or the flag repeated), numbers and
    switches as themselves, anything else as text that the config validates."""
    core = _without_none(flag.annotation)
    if typing.get_origin(core) is list:
        return Optional[list[str]] if flag.repeat else Optional[str]
    return Optional[core] if core in (bool, int, float) else Optional[str]


def _option_value(flag: Flag, value):
    """A given option as the setting's value: a comma list split (and cast to whole numbers
    for a list of them)."""
    core = _without_none(flag.annotation)
    if flag.repeat or typing.get_origin(core) is not list:
        return value
    items = split_csv(value)
    if typing.get_args(core) == (int,):
        try:
            return [int(x) for x in items]
        except ValueError:
            fail(f"--{flag.name} {value!r}: expected a comma list of whole numbers, such as 2,4")
    return items


def _option_names(flag: Flag) -> str:
    return f"--{flag.name}/--no-{flag.name}" if _without_none(flag.annotation) is bool else f"--{flag.name}"


def _overrides(flags: dict[str, Flag], given: dict, sets: list[str]) -> dict:
    tree: dict = {}
    for name, value in given.items():
        if value is not None:
            set_path(tree, flags[name].path, _option_value(flags[name], value))
    for item in sets:
        key, value = parse_assignment(item, "--set")
        set_path(tree, key, yaml.safe_load(value))
    return tree


def _sweep_values(method: str, preset, sweep: str) -> tuple[str, list]:
    key, eq, values = sweep.partition("=")
    key = key.strip()
    if not key:
        fail(f"--sweep {sweep!r}: name the setting before '=', e.g. --sweep sigma=0.01,0.02")
    entry = learn.METHODS[method]
    if not eq:
        if not entry.default_sweeps:
            fail(f"--sweep {sweep!r}: give the values, e.g. --sweep {key}=a,b,c")
        try:
            return key, entry.default_sweep(preset, key)
        except ValueError as exc:
            fail(str(exc))
    vals = [yaml.safe_load(v) for v in split_csv(values)]
    if not vals:
        fail(f"--sweep {sweep!r}: no values")
    repeated = next((v for k, v in enumerate(vals) if v in vals[:k]), None)
    if repeated is not None:  # checked before any run: the second would land in the first's folder
        fail(f"--sweep {sweep!r}: {key}={repeated} is given twice")
    return key, vals


def _sweep_runs(method: str, preset, out: Path, sweeps: list[str] | None, overrides: dict) -> list[tuple[Path, dict]]:
    """One run per value of ``--sweep KEY=a,b,c`` (``KEY`` alone: the method's values), each in
    OUT/KEY=V; several ``--sweep`` make a grid, OUT/KEY1=V1/KEY2=V2."""
    runs = [(out, overrides)]
    for sweep in sweeps or []:
        key, vals = _sweep_values(method, preset, sweep)
        grown = []
        for run_out, tree in runs:
            for v in vals:
                branch = copy.deepcopy(tree)
                set_path(branch, key, v)
                grown.append((run_out / (f"{key}={v:g}" if isinstance(v, (int, float)) else f"{key}={v}"), branch))
        runs = grown
    return runs


def _train_one(method: str, preset, config_file, out: Path, overrides: dict, resume: bool) -> dict:
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    try:
        config = learn.make_config(method, preset, config_file, resume_from=out if resume else None, **overrides)
    except (ValueError, OSError) as exc:
        fail(str(exc))
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.fields[status]}"),
                  TimeElapsedColumn(), console=err) as bar:
        task = bar.add_task(f"{method} -> {out}", total=None, status="starting")

        def progress(done, total, status):
            bar.update(task, completed=done, total=total, status=status)

        try:
            return learn.run(config, out, resume=resume, progress=progress, log=err.print).result
        except (ValueError, RuntimeError, OSError) as exc:
            fail(str(exc))


def _show(result: dict) -> None:
    used = f"{result['steps']:,} steps" if "steps" in result else f"{result.get('epochs')} epochs"
    rows = [(k, f"{v:.4f}") for k, v in (result.get("offline") or {}).items() if v is not None]
    for suite, entry in result["eval"].items():
        rows += summary_rows(entry["summary"], f"{suite}: ")
    print_table(f"{result['method']}" + (f" ({result['preset']})" if result.get("preset") else "")
                + f" -> {result['out']}: {used}, {result['wall_s']:.0f} s", rows)


def command_for(method: str):
    """The ``drivelab train METHOD`` command: common options + the method's flags."""
    entry = learn.METHODS[method]
    flags = {f.name.replace("-", "_"): f for f in settings.flags(entry.config).values()}
    params = [
        inspect.Parameter("out", inspect.Parameter.KEYWORD_ONLY, annotation=Optional[Path], default=typer.Option(
            None, help="required: the run directory (config.yaml, metrics.jsonl, checkpoints/, driver.pt, eval/, "
                       "result.json)")),
        inspect.Parameter("preset", inspect.Parameter.KEYWORD_ONLY, annotation=Optional[str],
                          default=typer.Option(None, help=(
                              f"one of {', '.join(entry.presets)} (default {entry.presets[0]})" if entry.presets
                              else "none: this method has no presets (its experiment files are in configs/)"))),
        inspect.Parameter("config_file", inspect.Parameter.KEYWORD_ONLY, annotation=Optional[Path],
                          default=typer.Option(None, "--config", help="experiment YAML, or the name of a shipped one (configs/); flags override it")),
        *[inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, annotation=_option_type(f),
                            default=typer.Option(None, _option_names(f), help=f.help)) for name, f in flags.items()],
        inspect.Parameter("set", inspect.Parameter.KEYWORD_ONLY, annotation=Optional[list[str]],
                          default=typer.Option(None, "--set", help="any other setting: KEY=VALUE (e.g. es.l2=0.01)")),
        inspect.Parameter("sweep", inspect.Parameter.KEYWORD_ONLY, annotation=Optional[list[str]],
                          default=typer.Option(None, help="KEY=a,b,c: one run per value in OUT/KEY=V; "
                                                          "repeat for a grid (OUT/KEY1=V1/KEY2=V2)")),
        inspect.Parameter("resume", inspect.Parameter.KEYWORD_ONLY, annotation=bool, default=typer.Option(
            False, help="continue the run in OUT from its last checkpoint (only budget, evaluation and compute may change)")),
        inspect.Parameter("json_out", inspect.Parameter.KEYWORD_ONLY, annotation=bool,
                          default=typer.Option(False, "--json", help="print one JSON object on stdout")),
    ]
    if entry.own_config_file:  # methods with a config file of their own (NEAT's INI) can write its default
        params.append(inspect.Parameter("write_config", inspect.Parameter.KEYWORD_ONLY, annotation=Optional[Path],
                                        default=typer.Option(None, help="write the method's default config file "
                                                                        "here and stop")))

    def command(**kw):
        target = kw.pop("write_config", None)
        if target is not None:
            err.print(f"wrote {entry.write_config(target)}")
            return
        out, preset, config_file = kw.pop("out"), kw.pop("preset"), kw.pop("config_file")
        if out is None:
            fail("--out RUN_DIR is required")
        sets, sweep, resume, json_out = kw.pop("set") or [], kw.pop("sweep"), kw.pop("resume"), kw.pop("json_out")
        if resume and (preset or config_file):
            fail("--resume continues the run's saved config.yaml; drop --preset / --config")
        overrides = _overrides(flags, kw, sets)
        results = [_train_one(method, preset, config_file, run_out, tree, resume)
                   for run_out, tree in _sweep_runs(method, preset, out, sweep, overrides)]
        if json_out:
            emit_json(results[0] if not sweep else {"sweep": results})
            return
        for r in results:
            _show(r)

    command.__signature__ = inspect.Signature(params)
    command.__annotations__ = {p.name: p.annotation for p in params}
    command.__doc__ = f"{entry.title}; evaluates the trained driver on the config's suites."
    return command


for _name in learn.METHODS:
    app.command(_name)(command_for(_name))
