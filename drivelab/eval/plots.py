"""Pictures of tracks and drives (matplotlib, Agg)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..files import atomic_path
from ..sim.topdown import TrackMap


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


END_STYLE = {"crash": ("X", "#d62728"), "off track": ("v", "#ff7f0e"), "time limit": ("D", "#7f7f7f"),
             "finished": ("*", "#2ca02c"), "laps done": ("*", "#2ca02c")}  # marker, colour


def plot_track(bank, slot: int, path: str | Path, trajectory: np.ndarray | None = None,
               title: str | None = None, size: int = 900, cte: np.ndarray | None = None,
               marks: np.ndarray | None = None, pixels_out: list | None = None,
               ends: list[tuple[float, float, str]] | None = None) -> Path:
    """The track as the simulator sees it (road, edges, walls), its lane centre,
    checkpoints every 10 m, start and finish, and optionally a driven trajectory
    (coloured by |cte| when given) with intervention marks and, with ``ends``, where each
    episode ended and why ((x, y, reason): crash, off track, time limit, finished, laps
    done). With ``pixels_out`` (a list), the (row, column) of every trajectory point in the
    written PNG is appended."""
    plt = _pyplot()
    path = Path(path)
    track = bank.track(slot)
    lo, hi = track.points.min(axis=0) - 15.0, track.points.max(axis=0) + 15.0  # axes fit the track
    aspect = float(np.clip((hi[1] - lo[1]) / (hi[0] - lo[0]), 0.45, 1.6))
    # a very wide (or tall) track: grow the short side to that aspect, so the map fills the
    # figure and its corners keep room for the legend and the close-up
    centre, half = (lo + hi) / 2, (hi - lo) / 2
    half = np.maximum(half, [half[1] / aspect, half[0] * aspect])
    lo, hi = centre - half, centre + half
    dpi, left, right = 110, 0.8, 0.2
    fig, ax = plt.subplots(figsize=(8, 1.2 + 6.8 * aspect), dpi=dpi)
    # margins fixed in inches: tight_layout would lay the text out once more, about a third of the cost
    w, h = fig.get_size_inches()
    fig.subplots_adjust(left=left / w, right=1 - right / w, bottom=0.6 / h, top=1 - 0.45 / h)
    # the map fills the axes, drawn at about their own resolution (``size`` at most) so that
    # matplotlib copies its pixels instead of resampling a larger image
    span = float((hi - lo).max())
    px = int(np.ceil((w - left - right) * dpi * span / (hi[0] - lo[0])))
    tmap = TrackMap(bank, slot, size=min(size, px), window=(*centre, span))
    extent = (tmap.x0, tmap.x0 + tmap.m * tmap.size, tmap.y1 - tmap.m * tmap.size, tmap.y1)
    ax.imshow(tmap.image, extent=extent, interpolation="nearest")
    lane = track.lane_centre_points()
    closed = (lambda a: np.vstack([a, a[:1]])) if track.closed else (lambda a: a)
    ax.plot(*closed(lane).T, "--", color="#e6be28", lw=0.8, label="lane centre")
    k0 = int(round(track.start_s / track.ds))
    k1 = len(lane) if track.finish_s is None else int(round(track.finish_s / track.ds)) + 1
    step = max(int(round(10.0 / track.ds)), 1)
    cps = lane[k0:k1:step]
    ax.plot(cps[:, 0], cps[:, 1], ".", color="#1f77b4", ms=3, label=f"checkpoints ({len(cps)}, every 10 m)")
    ax.plot(*lane[k0], "o", color="#2ca02c", ms=8, label="start")
    if track.finish_s is not None:
        ax.plot(*lane[min(k1 - 1, len(lane) - 1)], "s", color="#d62728", ms=8, label="finish")
    if trajectory is not None and len(trajectory) and cte is not None:
        sc = ax.scatter(trajectory[:, 0], trajectory[:, 1], c=np.abs(cte), s=2, cmap="plasma",
                        vmin=0.0, vmax=max(float(np.abs(cte).max()), 0.5), zorder=4)
        fig.colorbar(sc, ax=ax, shrink=0.7, label="|cte| (m)")
    elif trajectory is not None and len(trajectory):
        ax.plot(trajectory[:, 0], trajectory[:, 1], color="#ff7f0e", lw=1.2, label="driven")
    if marks is not None and len(marks):
        ax.plot(marks[:, 0], marks[:, 1], "x", color="#e41a1c", ms=8, mew=2,
                label=f"interventions ({len(marks)})", zorder=6)
    for reason in dict.fromkeys(r for _, _, r in ends or []):
        at = np.array([(x, y) for x, y, r in ends if r == reason])
        style = END_STYLE.get(reason, ("o", "#444444"))
        ax.plot(at[:, 0], at[:, 1], style[0], color=style[1], ms=9, mew=2, mfc="none", zorder=7,
                label=f"ended: {reason} ({len(at)})")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    legend_at = "best"
    if trajectory is not None and len(trajectory) and float((hi - lo).max()) > 200.0:  # small tracks: no need
        legend_at = _zoom_inset(ax, bank, slot, track, trajectory, cte, marks)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    lanes = f"{track.lanes} lane{'s' if track.lanes > 1 else ''} of {track.lane_width:.1f} m"
    ax.set_title(title or f"{track.style} seed {track.seed}: {track.length:.0f} m, {lanes}"
                 + (", walls" if track.walls else ""))
    ax.legend(loc=legend_at, fontsize=7)
    if pixels_out is not None and trajectory is not None and len(trajectory):
        fig.canvas.draw()
        xy = ax.transData.transform(np.asarray(trajectory[:, :2], dtype=np.float64))
        height = fig.canvas.get_width_height()[1]
        pixels_out.extend(np.stack([height - xy[:, 1], xy[:, 0]], axis=1).astype(int).tolist())
    with atomic_path(path) as tmp:
        fig.savefig(tmp, **_save_kwargs(path))
    plt.close(fig)
    return path


def _save_kwargs(path: Path) -> dict:
    """PNGs compressed at zlib level 1: a third of the time of the default level for a file
    about 15 % larger (a map picture is mostly flat colour)."""
    fmt = path.suffix.lstrip(".").lower() or "png"
    return {"format": fmt, **({"pil_kwargs": {"compress_level": 1}} if fmt == "png" else {})}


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


def _zoom_inset(ax, bank, slot, track, trajectory, cte, marks, span: float = 50.0) -> str:
    """A 50 m close-up where the drive was worst (largest |cte|, else its middle), so the
    trajectory and the lane centre can be told apart; its square is marked on the map.
    The inset takes the corner with the least road, the legend (whose place this returns)
    the corner of least road left: matplotlib's "best" would not avoid the inset."""
    from matplotlib.patches import Rectangle

    k = int(np.argmax(np.abs(cte))) if cte is not None and len(cte) == len(trajectory) else len(trajectory) // 2
    cx, cy = (float(v) for v in trajectory[k, :2])
    zmap = TrackMap(bank, slot, size=300, window=(cx, cy, span))
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    u = (track.points[:, 0] - x0) / (x1 - x0)
    v = (track.points[:, 1] - y0) / (y1 - y0)

    def road_in(x, y, w, h):  # track points in an axes-fraction box
        return int(((u >= x) & (u <= x + w) & (v >= y) & (v <= y + h)).sum())

    corners = {(0.01, 0.01): "lower left", (0.63, 0.01): "lower right", (0.01, 0.63): "upper left",
               (0.63, 0.63): "upper right"}
    fx, fy = min(corners, key=lambda c: road_in(*c, 0.36, 0.36))
    # the legend, about 0.36 x 0.2 of the axes, sits in the corner of least road left
    legend_corner = min((c for c in corners if c != (fx, fy)),
                        key=lambda c: road_in(c[0], 0.8 if c[1] > 0.5 else 0.0, 0.36, 0.2))
    ins = ax.inset_axes([fx, fy, 0.36, 0.36])
    ins.imshow(zmap.image, extent=(cx - span / 2, cx + span / 2, cy - span / 2, cy + span / 2), interpolation="bilinear")
    lane = track.lane_centre_points()
    ins.plot(*lane.T, "--", color="#e6be28", lw=1.0)
    ins.plot(trajectory[:, 0], trajectory[:, 1], color="#ff7f0e", lw=1.6)
    if marks is not None and len(marks):
        ins.plot(marks[:, 0], marks[:, 1], "x", color="#e41a1c", ms=8, mew=2)
    ins.set_xlim(cx - span / 2, cx + span / 2)
    ins.set_ylim(cy - span / 2, cy + span / 2)
    ins.set_xticks([])
    ins.set_yticks([])
    ins.text(0.03, 0.96, f"{span:.0f} m close-up" + (", largest |cte|" if cte is not None else ""), color="white",
             fontsize=7, va="top", transform=ins.transAxes)
    ax.add_patch(Rectangle((cx - span / 2, cy - span / 2), span, span, fill=False, ec="white", lw=1.0, zorder=7))
    return corners[legend_corner]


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
