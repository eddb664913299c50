"""The study's report: ``report.html`` (self-contained: images inline, videos beside it
in ``report_files/``) and ``report.md`` with the same tables.

Per suite: every learner's runs (mean +- std over seeds from 3 runs, the values and
"n = 1" / "n = 2" below that), and for learners with at least 3 runs the IQM and mean of
per-episode scores (each run's, averaged over runs) with 95 % t intervals over runs, an
interval plot per metric and the probability that one learner beats another. The study
file's tables in a paper's layout (``tables:``), each set point by point beside the paper's
own values where the file gives them (``paper:``). Then the
paper's claimed orderings with their verdicts (``claims:`` in the study file), each
learner's learning curve (its first seed), the tracks with the driven trajectories and the
videos of the best and worst episode, and the machine, versions, budgets and seeds the
numbers came from.
"""

from __future__ import annotations

import base64
import json
import os
import platform
import shutil
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from ..files import atomic_write
from . import stats
from .plan import Job, StudyConfig

# per-episode metrics the statistics run on: key, label, higher is better, format
METRICS = [("mlhp", "MLHP", True, "{:.1%}"), ("distance", "distance (m)", True, "{:.0f}"),
           ("interventions", "interventions per episode", False, "{:.2f}")]
SUMMARY = [("mlhp_mean", "MLHP", "{:.1%}"), ("distance_mean", "distance m", "{:.0f}"),
           ("laps_mean", "laps", "{:.2f}"), ("interventions_per_lap", "interventions / lap", "{:.2f}"),
           ("crash_rate", "crash rate", "{:.0%}"), ("eval_mean", "Eval", "{:.0f}")]


@dataclass
class Entry:
    """One learner's results: per seed, result.json and each suite's episodes."""

    name: str
    method: str
    title: str
    results: dict[int, dict] = field(default_factory=dict)
    episodes: dict[str, dict[int, list[dict]]] = field(default_factory=dict)  # suite -> seed -> episodes
    dirs: dict[int, Path] = field(default_factory=dict)

    def scores(self, suite: str, key: str) -> np.ndarray | None:
        """(seeds, episodes) matrix of one metric; None where a value is missing."""
        per_seed = self.episodes.get(suite, {})
        if not per_seed:
            return None
        rows = [[e.get(key) for e in eps] for _, eps in sorted(per_seed.items())]
        if any(v is None for r in rows for v in r):
            return None
        return np.asarray(rows, dtype=np.float64)


def learner_title(lr) -> str:
    """A learner's name in the report's tables: its title, else its method and preset."""
    return lr.title or (lr.method + (f" ({lr.preset})" if lr.preset else ""))


def suite_dir(suite: str) -> str:
    return suite.replace("/", "_")


def collect(study: StudyConfig, jobs: list[Job]) -> list[Entry]:
    titles = {lr.name: learner_title(lr) for lr in study.learners}
    entries: dict[str, Entry] = {}
    for job in jobs:
        if job.kind != "run" or not job.done:
            continue
        e = entries.setdefault(job.learner, Entry(job.learner, job.method, titles[job.learner]))
        e.results[job.seed] = json.loads((job.out / "result.json").read_text())
        e.dirs[job.seed] = job.out
        for suite in study.suites:
            path = job.out / "eval" / suite_dir(suite) / "results.json"
            if path.is_file():
                e.episodes.setdefault(suite, {})[job.seed] = json.loads(path.read_text())["episodes"]
    return [entries[lr.name] for lr in study.learners if lr.name in entries]


def budget_text(result: dict) -> str:
    b = result.get("budget") or {}
    parts = []
    if result.get("steps") is not None:
        parts.append(f"{result['steps']:,} steps")
    elif "generations" in b:
        parts.append(f"{result.get('generations', b['generations'])} generations")
    elif result.get("method") == "dagger":
        parts.append(f"{result['iterations']} iterations of {result['iteration_length']} states")
    elif result.get("epochs") is not None:
        parts.append(f"{result['epochs']} epochs")
    if b.get("minutes"):
        parts.append(f"<= {b['minutes']} min")
    return ", ".join(parts) or "-"


def fmt(value, spec: str) -> str:
    return "-" if value is None or (isinstance(value, float) and np.isnan(value)) else spec.format(value)


def suite_tables(entries: list[Entry], suite: str) -> dict:
    """The rows of one suite's tables: summaries, IQM and mean intervals over runs and
    probabilities of improvement."""
    summary_rows = []
    for e in entries:
        sums = [r["eval"][suite]["summary"] for r in e.results.values() if suite in r.get("eval", {})]
        first = next(iter(e.results.values()))
        summary_rows.append([e.title, budget_text(first), f"n = {len(sums)}",
                             *[stats.runs_text([s.get(k) for s in sums], spec, count=False) for k, _, spec in SUMMARY],
                             fmt(float(np.mean([r.get("train_s", r["wall_s"])  # AGBC results before train_s: wall
                                                 for r in e.results.values()])), "{:.0f}")])
    from ..eval.suites import get_suite

    intervene = get_suite(suite).episodes[0].termination == "intervene"
    intervals = {}
    for key, label, higher, spec in METRICS:
        if key == "interventions" and not intervene:
            continue  # a suite that ends episodes instead never intervenes
        rows, few = [], []
        for e in entries:
            s = e.scores(suite, key)
            if s is None:
                continue
            if len(s) < stats.MIN_RUNS:  # no interval from 1 or 2 runs: their IQMs and the count
                few.append((e.title, [stats.iqm(r) for r in s]))
                continue
            point, lo, hi = stats.run_interval(s, statistic=stats.iqm)
            mean, mlo, mhi = stats.run_interval(s, statistic=np.mean)
            rows.append((e.title, point, lo, hi, mean, mlo, mhi, len(s)))
        if rows or few:
            intervals[key] = {"label": label, "higher": higher, "spec": spec, "rows": rows, "few": few}
    poi = []
    mlhp = [(e.title, e.scores(suite, "mlhp")) for e in entries]
    mlhp = [(t, s) for t, s in mlhp if s is not None and len(s) >= stats.MIN_RUNS]
    for tx, x in mlhp:
        row = [tx]
        for ty, y in mlhp:
            row.append("" if tx == ty else "{:.2f}".format(stats.probability_of_improvement(x, y)))
        poi.append(row)
    return {"summary_header": ["learner", "budget", "runs", *[label for _, label, _ in SUMMARY], "train s"],
            "summary": summary_rows, "intervals": intervals, "poi_header": [""] + [t for t, _ in mlhp], "poi": poi}


def lookup(result: dict, key: str, suite: str | None):
    """A column's value in one run's result.json (None where it has none)."""
    if key.startswith("summary."):
        node = result.get("eval", {}).get(suite, {}).get("summary", {})
        key = key.split(".", 1)[1]
    else:
        node = result
    while key:  # the longest key that matches at each level: "offline.acc_0.1" is offline -> "acc_0.1"
        if not isinstance(node, dict):
            return None
        head = next((k for k in sorted(node, key=len, reverse=True)
                     if isinstance(k, str) and (key == k or key.startswith(k + "."))), None)
        if head is None:
            return None
        node, key = node[head], key[len(head) + 1:]
    return node if isinstance(node, (int, float)) and not isinstance(node, bool) else None


def paper_tables(study: StudyConfig, entries: list[Entry]) -> list[dict]:
    """The study file's tables: learners as rows, mean +- std over seeds per column; where the
    table has the paper's values, ``against`` sets each beside the runs' (:func:`against_paper`)."""
    by_name = {e.name: e for e in entries}
    titles = {lr.name: learner_title(lr) for lr in study.learners}
    out = []
    for t in study.tables:
        rows, against = [], []
        for name in t.learners or [lr.name for lr in study.learners]:
            e = by_name.get(name)
            if e is None:
                rows.append([titles.get(name, name)] + ["not run"] * len(t.columns) + ["0"])
                continue
            cells = []
            for c, paper in zip(t.columns, t.paper.get(name, [None] * len(t.columns))):
                values = [lookup(r, c.key, t.suite) for r in e.results.values()]
                have = [v for v in values if v is not None]
                cell = stats.runs_text(have, c.format, count=False)
                if len(have) < len(values):  # e.g. runs that never lapped: "- (0 of 5)"
                    cell += f" ({len(have)} of {len(values)})"
                cells.append(cell)
                if paper is not None and have:
                    against.append([e.title, c.label or c.key, *against_paper(have, paper, c.format)])
            rows.append([e.title] + cells + [f"n = {len(e.results)}"])
        out.append({"title": t.title, "note": t.note, "rows": rows,
                    "header": ["learner"] + [c.label or c.key for c in t.columns] + ["runs"],
                    "against": against, "paper_source": t.paper_source,
                    "against_header": ["learner", "measure", "the paper", "here", "here - the paper [95 % CI]",
                                       "the paper's value lies"]})
    return out


def against_paper(values: list[float], paper: float, spec: str) -> list[str]:
    """The paper's value, the runs', their mean's difference from it with its t interval over
    runs (from 3 runs), and where the paper's value lies: inside the interval, above or below
    it. The paper's value is taken as exact: it is one number, with no spread published."""
    here = stats.runs_text(values, spec)
    if len(values) < stats.MIN_RUNS:
        return [spec.format(paper), here, spec.format(float(np.mean(values)) - paper), f"n = {len(values)}: no interval"]
    mean, low, high = stats.mean_interval(values)
    where = "inside the interval" if low <= paper <= high else "above the interval" if paper > high else "below the interval"
    return [spec.format(paper), here, f"{spec.format(mean - paper)} [{spec.format(low - paper)}, "
                                      f"{spec.format(high - paper)}]", where]


def claim_tables(study: StudyConfig, entries: list[Entry]) -> list[dict]:
    """Each claimed ordering, pair by pair: the difference of the arms' means over runs, its
    95 % Welch interval (from 3 runs per arm) and the verdict: ``rows`` as printed,
    ``verdicts`` as computed (:func:`.stats.verdict`'s dict, with the pair's learners)."""
    by_name = {e.name: e for e in entries}
    titles = {lr.name: learner_title(lr) for lr in study.learners}
    out = []
    for c in study.claims:
        rows, verdicts = [], []
        for a in c.better:
            for b in c.worse:
                xs = [lookup(r, c.key, c.suite) for r in by_name[a].results.values()] if a in by_name else []
                ys = [lookup(r, c.key, c.suite) for r in by_name[b].results.values()] if b in by_name else []
                v = stats.verdict(xs, ys, c.higher_is_better)
                diff = fmt(v["diff"], c.format)
                ci = "-" if v["low"] is None else f"[{fmt(v['low'], c.format)}, {fmt(v['high'], c.format)}]"
                rows.append([f"{titles[a]} vs {titles[b]}", stats.runs_text(xs, c.format), stats.runs_text(ys, c.format), diff,
                             ci, v["verdict"]])
                verdicts.append({**v, "better": a, "worse": b})
        out.append({"text": c.text, "key": c.key, "suite": c.suite, "rows": rows, "verdicts": verdicts,
                    "header": ["pair", "first", "second", "difference", "95 % CI", "verdict"]})
    return out


def interval_plot(tables: dict, suite: str, path: Path) -> Path | None:
    from ..eval.plots import _pyplot, _save

    metrics = {k: m for k, m in tables["intervals"].items() if m["rows"]}
    if not metrics:
        return None
    plt = _pyplot()
    # 1.3 in for the title and the axis labels, so a study with one learner so far stays legible
    fig, axes = plt.subplots(1, len(metrics), figsize=(4.2 * len(metrics), 1.3 + 0.45 * max(
        len(m["rows"]) for m in metrics.values())), squeeze=False)
    for ax, (key, m) in zip(axes[0], metrics.items()):
        names = [r[0] for r in m["rows"]][::-1]
        pts = np.array([r[1:4] for r in m["rows"]][::-1])
        y = np.arange(len(names))
        ax.barh(y, pts[:, 2] - pts[:, 1], left=pts[:, 1], height=0.6, color="#9ecae1", label="95% CI")
        ax.plot(pts[:, 0], y, "|", color="#08519c", markersize=16, markeredgewidth=2.5, label="IQM")
        ax.set_yticks(y, names if ax is axes[0][0] else [""] * len(names), fontsize=8)
        ax.set_xlabel(m["label"] + ("" if m["higher"] else " (lower is better)"), fontsize=9)
        ax.grid(axis="x", alpha=0.3)
    fig.suptitle(f"{suite}: IQM of each run's episodes, mean over runs, 95% t intervals", fontsize=10)
    return _save(plt, fig, path)


def selection_statement(study: StudyConfig, entries: list[Entry]) -> str:
    """How the study's learners chose their networks, said once: the rule the runs record
    (result.json's ``selection``), learner by learner where they differ."""
    rules: dict[str, list[str]] = {}
    for e in entries:
        for r in e.results.values():
            rule = r.get("selection") or ("the method's own (" + e.method + ")" if "selection" in r else
                                          "not recorded (a run from before the selection protocol)")
            if e.title not in rules.setdefault(rule, []):
                rules[rule].append(e.title)
    if len(rules) == 1:
        return f"every learner: {next(iter(rules))}"
    return "; ".join(f"{rule}: {', '.join(titles)}" for rule, titles in rules.items())


def machine() -> dict:
    import torch

    import drivelab

    return {"drivelab": drivelab.__version__, "python": platform.python_version(), "torch": torch.__version__,
            "numpy": np.__version__, "platform": platform.platform(), "cpus": os.cpu_count(),
            "gpu": torch.cuda.get_device_name(0) if torch.cuda.is_available() else "none",
            "generated": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}


def _inline(path: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode()


def unfinished(jobs: list[Job]) -> list[str]:
    """The runs not finished, each with how far it has come when it has started (its last
    metrics row: a long study's report says what is under way, not only what is missing)."""
    from ..learn.rundir import RunDir

    out = []
    for job in jobs:
        if job.kind != "run" or job.done:
            continue
        rows = [r for r in RunDir(job.out).metrics() if isinstance(r, dict) and isinstance(r.get("steps"), int)]
        budget = job.settings.get("budget_steps")
        out.append(job.key if not rows else f"{job.key} (under way: {rows[-1]['steps']:,}"
                   + (f" of {budget:,}" if isinstance(budget, int) else "") + " steps)")
    return out


def write_report(study: StudyConfig, jobs: list[Job], out: str | Path) -> dict[str, Path]:
    """report.html and report.md in ``out`` from the finished runs of ``jobs``."""
    from jinja2 import Environment, PackageLoader, select_autoescape

    out = Path(out)
    files = out / "report_files"
    if files.exists():
        shutil.rmtree(files)
    files.mkdir(parents=True)
    entries = collect(study, jobs)
    if not entries:
        raise ValueError(f"{out}: no finished runs to report on yet")
    suites = []
    for suite in study.suites:
        tables = suite_tables(entries, suite)
        plot = interval_plot(tables, suite, files / f"intervals_{suite_dir(suite)}.png")
        suites.append({"name": suite, "tables": tables, "plot": _inline(plot) if plot else None,
                       "plot_file": plot.relative_to(out).as_posix() if plot else None})
    learners = []
    for e in entries:
        first = min(e.dirs)
        run = e.dirs[first]
        curve = run / "learning_curve.png"
        views = []
        for suite in study.suites:
            d = run / "eval" / suite_dir(suite)
            tracks = sorted(d.glob("track_*.png"))[:2]
            videos = []
            for label in ("best", "worst"):
                for src in sorted(d.glob(f"{label}_episode.*")):
                    dst = files / f"{e.name}_{suite_dir(suite)}_{src.name}"
                    shutil.copy(src, dst)
                    videos.append({"label": label, "src": dst.relative_to(out).as_posix(),
                                   "kind": "video" if src.suffix == ".mp4" else "image"})
            views.append({"suite": suite, "tracks": [_inline(t) for t in tracks], "videos": videos})
        learners.append({"name": e.name, "title": e.title, "method": e.method, "seed": first,
                         "curve": _inline(curve) if curve.is_file() else None, "views": views,
                         "budget": budget_text(e.results[first]), "seeds": sorted(e.results)})
    context = {"study": study, "suites": suites, "learners": learners, "machine": machine(),
               "selection": selection_statement(study, entries),
               "paper_tables": paper_tables(study, entries), "claims": claim_tables(study, entries),
               "missing": unfinished(jobs)}
    env = Environment(loader=PackageLoader("drivelab.study", "templates"), autoescape=select_autoescape(["html"]))
    html = env.get_template("report.html").render(**context)
    atomic_write(out / "report.html", html)
    atomic_write(out / "report.md", markdown(context))
    return {"html": out / "report.html", "md": out / "report.md"}


def md_table(header: list[str], rows: list[list[str]]) -> list[str]:
    """A markdown table's lines."""
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + ["| " + " | ".join(r) + " |" for r in rows]


def markdown(context: dict) -> str:
    study, m = context["study"], context["machine"]
    lines = [f"# Study `{study.name}`", "", study.description.strip(), "",
             f"Seeds {', '.join(map(str, study.seeds))}; budget: " +
             (f"{study.budget.steps:,} environment steps" if study.budget.steps else "each method's own") +
             (f", at most {study.budget.minutes} minutes a run" if study.budget.minutes else "") +
             f". drivelab {m['drivelab']}, Python {m['python']}, torch {m['torch']}, {m['cpus']} CPUs, "
             f"GPU: {m['gpu']}; {m['generated']}.", "", f"Selection: {context['selection']}.", ""]
    for t in context["paper_tables"]:
        lines += [f"## {t['title']}", "", *md_table(t["header"], t["rows"]), ""] + ([t["note"], ""] if t["note"] else [])
        if t["against"]:
            source = f" ({t['paper_source']})" if t["paper_source"] else ""
            lines += [f"Against the paper{source}, point by point: the paper's value is one number, so the "
                      f"interval is that of the runs' mean (none from fewer than {stats.MIN_RUNS} runs).", "",
                      *md_table(t["against_header"], t["against"]), ""]
    if context["claims"]:
        lines += ["## Claims", "", f"Each ordering a paper claims, pair by pair: the difference of the two learners' means "
                  f"over runs and its 95 % Welch t interval (unequal variances; a bootstrap over 3 runs covers "
                  f"too little). Supported: the interval excludes 0 in the claimed direction; contradicted: the other "
                  f"way; with fewer than {stats.MIN_RUNS} runs a side, no interval and not resolved.", ""]
        for c in context["claims"]:
            where = f" on {c['suite']}" if c["suite"] else ""
            lines += [f"**{c['text']}** (`{c['key']}`{where})", "", *md_table(c["header"], c["rows"]), ""]
    for s in context["suites"]:
        t = s["tables"]
        lines += [f"## {s['name']}", "", *md_table(t["summary_header"], t["summary"]), ""]
        for key, iv in t["intervals"].items():
            lines += [f"IQM and mean of {iv['label']}: each run's over the suite's episodes, averaged over runs, with "
                      f"95 % t intervals over runs (learners with at least {stats.MIN_RUNS} runs):", ""]
            sp = iv["spec"]
            lines += md_table(["learner", "runs", "IQM", "95 % CI", "mean", "95 % CI"],
                               [[r[0], str(r[7]), fmt(r[1], sp), f"[{fmt(r[2], sp)}, {fmt(r[3], sp)}]",
                                 fmt(r[4], sp), f"[{fmt(r[5], sp)}, {fmt(r[6], sp)}]"] for r in iv["rows"]]
                               + [[title, str(len(v)), ", ".join(fmt(x, sp) for x in v), f"n = {len(v)}: no interval",
                                   "", ""] for title, v in iv["few"]]) + [""]
        if t["poi"]:
            lines += ["Probability that the row's learner has the higher MLHP than the column's, episode by episode "
                      "over every pair of their runs (a point estimate; the claims' intervals are the test; learners "
                      f"with at least {stats.MIN_RUNS} runs):", "",
                      *md_table(t["poi_header"], t["poi"]), ""]
        if s["plot_file"]:
            lines += [f"![intervals on {s['name']}]({s['plot_file']})", ""]
    if context["missing"]:
        lines += [f"Not finished yet: {', '.join(context['missing'])}.", ""]
    return "\n".join(lines) + "\n"
