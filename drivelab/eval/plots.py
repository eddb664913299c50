"""Plots of learning curves, comparisons, data and networks (matplotlib, Agg); track
pictures are drawn by :mod:`drivelab.eval.track_picture`."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def bar_plots(results: list[dict], metrics: list[tuple[str, str, str]], out: str | Path) -> list[Path]:
    """One bar chart per metric defined in at least one of the results; ``metrics`` are
    (key, label, kind) as the tables have them, so fractions are drawn in percent as the
    tables print them."""
    plt = _pyplot()
    out = Path(out)
    labels = [f"{r['driver']}\n{r['suite']}" for r in results]
    written = []
    for key, title, kind in metrics:
        values = [r["summary"].get(key) for r in results]
        if all(v is None for v in values):
            continue
        scale = 100.0 if kind == "pct" else 1.0
        fig, ax = plt.subplots(figsize=(max(4, 1.4 * len(results)), 3.5), dpi=100)
        ax.bar(range(len(results)), [0 if v is None else scale * v for v in values], color="#4c72b0")
        ax.set_xticks(range(len(results)), labels, fontsize=8)
        ax.set_xlabel("driver, suite")
        ax.set_ylabel(f"{title} (%)" if kind == "pct" else title)
        ax.set_title(title)
        fig.tight_layout()
        path = out / f"compare_{key}.png"
        fig.savefig(path)
        plt.close(fig)
        written.append(path)
    return written


def _save(plt, fig, path: str | Path) -> Path:
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_curves(rows: list[dict], x: tuple[str, str], panels: list[tuple[str, list[tuple[str, str]]]],
                path: str | Path, title: str = "") -> Path:
    """Learning curves from ``rows`` (a metrics.jsonl): one labelled panel per (y label,
    [(key, legend)]), all against ``x = (key, axis label)``."""
    plt = _pyplot()
    fig, axes = plt.subplots(len(panels), 1, figsize=(7, 2.6 * len(panels) + 0.6), dpi=100, sharex=True,
                             squeeze=False)
    xkey, xlabel = x
    xs = [r.get(xkey) for r in rows]
    for ax, (ylabel, series) in zip(axes[:, 0], panels):
        for key, label in series:
            pts = [(a, r.get(key)) for a, r in zip(xs, rows) if a is not None and r.get(key) is not None]
            if pts:
                ax.plot(*zip(*pts), label=label, lw=1.5, marker="." if len(pts) < 30 else None)
        ax.set_ylabel(ylabel, fontsize=9)
        ax.grid(alpha=0.3)
        if ax.lines:
            ax.legend(loc="best", fontsize=8)
        else:  # e.g. DAgger without validation drives: say so rather than show empty axes silently
            ax.text(0.5, 0.5, "not measured in this run", ha="center", va="center", transform=ax.transAxes,
                    fontsize=9, color="#777777")
    axes[-1, 0].set_xlabel(xlabel)
    axes[0, 0].set_title(title)
    return _save(plt, fig, path)


def plot_histograms(log, balanced_idx, balance: str, path: str | Path, bins: int = 25) -> Path:
    """Steering and throttle histograms of a driving log, before and after balancing."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), dpi=100)
    for ax, values, name, rng in ((axes[0], log.steering, "steering", (-1, 1)), (axes[1], log.throttle, "throttle", (0, 1))):
        ax.hist(np.clip(values, *rng), bins=bins, range=rng, alpha=0.6, label=f"recorded ({len(values):,})")
        ax.hist(np.clip(values[balanced_idx], *rng), bins=bins, range=rng, histtype="step", lw=2,
                label=f"after {balance} ({len(balanced_idx):,})")
        ax.set_title(name)
        ax.legend(fontsize=8)
    return _save(plt, fig, path)


def plot_neat_network(genome, config, path: str | Path, title: str = "") -> Path:
    """A NEAT genome's network: inputs left, outputs right, hidden nodes by depth;
    enabled connections green (positive) or red (negative), width by |weight|."""
    import neat

    plt = _pyplot()
    gc = config.genome_config
    names = [f"ray {i}" for i in range(12)] + ["v forward", "v lateral", "accel"]
    outs = ["gas", "reverse", "left", "right"]
    conns = [c.key for c in genome.connections.values() if c.enabled]
    layers, _ = neat.graphs.feed_forward_layers(gc.input_keys, gc.output_keys, conns)
    depth = {k: 0 for k in gc.input_keys}
    for d, layer in enumerate(layers, start=1):
        for node in layer:
            depth[node] = d
    last = max(len(layers), 1) + 1
    for k in gc.output_keys:
        depth[k] = last
    for k in genome.nodes:  # nodes no output needs
        depth.setdefault(k, last - 0.5)
    pos, columns = {}, {}
    for k, d in sorted(depth.items(), key=lambda kv: (kv[1], kv[0])):
        columns.setdefault(d, []).append(k)
    for d, keys in columns.items():
        for i, k in enumerate(keys):
            pos[k] = (d, (i + 0.5) / len(keys))
    fig, ax = plt.subplots(figsize=(9, 6), dpi=110)
    wmax = max([abs(genome.connections[c].weight) for c in conns] + [1e-6])
    for a, b in conns:
        if a in pos and b in pos:
            w = genome.connections[(a, b)].weight
            ax.plot(*zip(pos[a], pos[b]), color="#2a9d4b" if w > 0 else "#d1495b", lw=0.3 + 2.5 * abs(w) / wmax,
                    alpha=0.7, zorder=1)
    for k, (x, y) in pos.items():
        kind = "in" if k in gc.input_keys else "out" if k in gc.output_keys else "hidden"
        ax.scatter([x], [y], s=120, zorder=2, color={"in": "#4c78a8", "out": "#f58518", "hidden": "#999999"}[kind])
        label = names[-k - 1] if kind == "in" else outs[k] if kind == "out" else ""
        if label:
            ax.annotate(label, (x, y), xytext=(-6 if kind == "in" else 6, 0), textcoords="offset points",
                        ha="right" if kind == "in" else "left", va="center", fontsize=7)
    ax.set_xlim(-0.8, last + 0.8)
    ax.set_axis_off()
    ax.set_title(title or f"genome {genome.key}: {len(genome.nodes)} nodes, {len(conns)} enabled connections")
    return _save(plt, fig, path)


def plot_species(rows: list[dict], path: str | Path) -> Path:
    """Species over generations: their sizes (stacked) and each one's best fitness."""
    plt = _pyplot()
    gens = [r["generation"] for r in rows]
    ids = sorted({int(k) for r in rows for k in r.get("species_size", {})})
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6.5), dpi=110, sharex=True)
    sizes = np.array([[r.get("species_size", {}).get(str(s), 0) for r in rows] for s in ids], dtype=float)
    if len(ids):
        top.stackplot(gens, sizes, labels=[f"species {s}" for s in ids])
    top.set_ylabel("genomes per species")
    for s in ids:
        best = [r.get("species_best", {}).get(str(s)) for r in rows]
        xs = [g for g, b in zip(gens, best) if b is not None]
        bottom.plot(xs, [b for b in best if b is not None], marker=".", lw=1, label=f"species {s}")
    bottom.plot(gens, [r["fitness_mean"] for r in rows], "k--", lw=1, label="population mean")
    bottom.set_ylabel("best fitness in species")
    bottom.set_xlabel("generation")
    if len(ids) <= 12:
        bottom.legend(fontsize=7, ncol=3)
    return _save(plt, fig, path)


def plot_genome(genome: str, path: str | Path, title: str = "") -> Path:
    """An AGBC genome as a row of blocks: skip units as boxes as tall as their channels
    (log scale), pool units as narrow bars; the genome string beneath (the AGBC paper's Fig. 9)."""
    from ..models.agbc import parse

    plt = _pyplot()
    units = parse(genome)
    fig, ax = plt.subplots(figsize=(max(4.0, 0.9 * len(units) + 1.5), 2.6))
    x = 0.0
    ax.add_patch(plt.Rectangle((x, -0.5), 0.5, 1.0, color="#cccccc"))
    ax.text(x + 0.25, 0.65, "image", ha="center", fontsize=7)
    x += 0.8
    for u in units:
        if u.startswith("S"):
            h = 0.4 + 0.25 * np.log2(int(u[1:]) / 32)
            ax.add_patch(plt.Rectangle((x, -h / 2), 0.7, h, color="#6baed6"))
            ax.text(x + 0.35, h / 2 + 0.08, u[1:], ha="center", fontsize=7)
            x += 0.9
        else:
            ax.add_patch(plt.Rectangle((x, -0.3), 0.2, 0.6, color="#fd8d3c" if u == "Pmax" else "#74c476"))
            ax.text(x + 0.1, 0.38, u[1:], ha="center", fontsize=6)
            x += 0.4
    ax.add_patch(plt.Rectangle((x, -0.15), 0.4, 0.3, color="#969696"))
    ax.text(x + 0.2, 0.22, "GAP+FC", ha="center", fontsize=6)
    ax.set_xlim(-0.2, x + 0.6)
    ax.set_ylim(-0.9, 1.0)
    ax.axis("off")
    ax.set_title((title + "\n" if title else "") + "-".join(units), fontsize=8)
    return _save(plt, fig, path)
