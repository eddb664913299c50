"""A track's picture: the map as the simulator sees it (road, edges, walls), the lane
centre, checkpoints every 10 m, start and finish, and a driven trajectory coloured by
|cte|, with interventions and where each episode ended and why.

Drawn in pixels with Pillow rather than through matplotlib's figure machinery: an
evaluation writes one picture per track (20 for a 20-track suite), and matplotlib's
axes, ticks, legend and colour bar cost about 0.6 s a picture where this takes a few
tens of ms. The picture keeps a plot's parts: axes in metres with ticks, a title, a
legend, a colour bar for |cte|, and on long tracks a 50 m close-up where |cte| was
largest.
"""

from __future__ import annotations

import importlib.util
import math
import struct
import zlib
from functools import lru_cache
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from ..files import atomic_path, atomic_write
from ..sim.topdown import TRAIL, TrackMap, map_image

LANE_CENTRE = (230, 190, 40)
CHECKPOINT = (31, 119, 180)
START = (44, 160, 44)
FINISH = (214, 39, 40)
INTERVENTION = (228, 26, 28)
END_STYLE = {"crash": ("x", (214, 39, 40)), "off track": ("v", (255, 127, 14)), "time limit": ("D", (127, 127, 127)),
             "finished": ("*", (44, 160, 44)), "laps done": ("*", (44, 160, 44))}  # marker, colour
TEXT = (20, 20, 20)
LEFT, TOP, BOTTOM = 72, 46, 58  # margins in pixels: tick labels and axis titles, the title
ZOOM_SPAN = 50.0  # metres across the close-up
PICTURE_FORMATS = (".png", ".pdf")


@lru_cache(maxsize=8)
def font(size: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    """DejaVu Sans (shipped with matplotlib) at ``size`` pixels, else Pillow's own font."""
    spec = importlib.util.find_spec("matplotlib")
    if spec is not None and spec.origin:
        ttf = Path(spec.origin).parent / "mpl-data" / "fonts" / "ttf" / "DejaVuSans.ttf"
        if ttf.is_file():
            return ImageFont.truetype(str(ttf), size)
    return ImageFont.load_default(size)


@lru_cache(maxsize=1)
def plasma() -> np.ndarray:
    """matplotlib's plasma colour map as a (256, 3) uint8 table."""
    from matplotlib import colormaps

    return (colormaps["plasma"](np.linspace(0.0, 1.0, 256))[:, :3] * 255.0 + 0.5).astype(np.uint8)


def nice_ticks(lo: float, hi: float, about: int = 6) -> np.ndarray:
    """Round tick values inside [lo, hi], about ``about`` of them (steps of 1, 2, 2.5 or 5 x 10^k)."""
    raw = (hi - lo) / about
    k = 10.0 ** math.floor(math.log10(raw))
    step = min((s * k for s in (1.0, 2.0, 2.5, 5.0, 10.0)), key=lambda s: abs(s - raw))
    first = math.ceil(lo / step - 1e-9) * step
    return np.arange(first, hi + 1e-9 * step, step)


def pixels(xy, x0: float, y1: float, m: float) -> np.ndarray:
    """World metres -> (column, row) floats in an image whose top-left corner is (x0, y1),
    ``m`` metres a pixel."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    return np.stack([(xy[:, 0] - x0) / m, (y1 - xy[:, 1]) / m], axis=1)


def label(value: float) -> str:
    return f"{value:.10g}".replace("-", "\u2212")


def plot_track(bank, slot: int, path: str | Path, trajectory: np.ndarray | None = None,
               title: str | None = None, width: int = 880, cte: np.ndarray | None = None,
               marks: np.ndarray | None = None, pixels_out: list | None = None,
               ends: list[tuple[float, float, str]] | None = None) -> Path:
    """Write the track's picture to ``path`` (PNG, or PDF), ``width`` pixels wide, with
    optionally a driven trajectory (coloured by |cte| when given), intervention marks and,
    with ``ends``, where each episode ended and why ((x, y, reason): crash, off track, time
    limit, finished, laps done). With ``pixels_out`` (a list), the (row, column) of every
    trajectory point in the written picture is appended."""
    path = Path(path)
    if path.suffix.lower() not in PICTURE_FORMATS:
        raise ValueError(f"{path}: a track picture is written as {' or '.join(PICTURE_FORMATS)}")
    track = bank.track(slot)
    drove = trajectory is not None and len(trajectory) > 0
    coloured = drove and cte is not None and len(cte) == len(trajectory)
    lo, hi = track.points.min(axis=0) - 15.0, track.points.max(axis=0) + 15.0  # axes fit the track
    aspect = float(np.clip((hi[1] - lo[1]) / (hi[0] - lo[0]), 0.45, 1.6))
    # a very wide (or tall) track: grow the short side to that aspect, so the map fills the
    # axes and its corners keep room for the legend and the close-up
    centre, half = (lo + hi) / 2, (hi - lo) / 2
    half = np.maximum(half, [half[1] / aspect, half[0] * aspect])
    right = 112 if coloured else 24  # the colour bar's room
    plot_w = width - LEFT - right
    m = 2.0 * half[0] / plot_w  # metres per pixel, the same both ways
    plot_h = int(round(2.0 * half[1] / m))
    x_lo, y_hi = centre[0] - half[0], centre[1] + plot_h * m / 2  # the axes' top-left corner in metres
    plot = Image.fromarray(map_image(bank, slot, x_lo, y_hi, m, (plot_h, plot_w)))
    draw = ImageDraw.Draw(plot)

    def to_px(xy) -> np.ndarray:
        return pixels(xy, x_lo, y_hi, m)

    lane = track.lane_centre_points()
    lane_px = to_px(np.vstack([lane, lane[:1]]) if track.closed else lane)
    dashed(draw, lane_px, LANE_CENTRE)
    legend = [(("dash", LANE_CENTRE), "lane centre")]
    k0 = int(round(track.start_s / track.ds))
    k1 = len(lane) if track.finish_s is None else int(round(track.finish_s / track.ds)) + 1
    cps = to_px(lane[k0:k1:max(int(round(10.0 / track.ds)), 1)])
    for c, r in cps:
        draw.ellipse([c - 1.6, r - 1.6, c + 1.6, r + 1.6], fill=CHECKPOINT)
    legend.append((("dot", CHECKPOINT), f"checkpoints ({len(cps)}, every 10 m)"))
    marker(draw, to_px(lane[k0])[0], "o", START, 6, filled=True)
    legend.append((("o", START), "start"))
    if track.finish_s is not None:
        marker(draw, to_px(lane[min(k1 - 1, len(lane) - 1)])[0], "s", FINISH, 6, filled=True)
        legend.append((("s", FINISH), "finish"))
    vmax = max(float(np.abs(cte).max()), 0.5) if coloured else 0.0
    traj_px = to_px(trajectory[:, :2]) if drove else np.zeros((0, 2))
    if coloured:
        img = np.asarray(plot).copy()
        lut = plasma()[np.minimum((np.abs(cte) / vmax * 255.0).astype(np.int64), 255)]
        cc, rr = np.rint(traj_px).astype(np.int64).T
        for dr in (-1, 0, 1):  # 3 px dots: a continuous band along the drive
            for dc in (-1, 0, 1):
                ok = (rr + dr >= 0) & (rr + dr < plot_h) & (cc + dc >= 0) & (cc + dc < plot_w)
                img[rr[ok] + dr, cc[ok] + dc] = lut[ok]
        plot = Image.fromarray(img)
        draw = ImageDraw.Draw(plot)
    elif drove:
        draw.line([tuple(p) for p in traj_px], fill=TRAIL, width=2)
        legend.append((("line", TRAIL), "driven"))
    if marks is not None and len(marks):
        for p in to_px(marks[:, :2]):
            marker(draw, p, "x", INTERVENTION, 5)
        legend.append((("x", INTERVENTION), f"interventions ({len(marks)})"))
    for reason in dict.fromkeys(r for _, _, r in ends or []):
        shape, colour = END_STYLE.get(reason, ("o", (68, 68, 68)))
        at = [(x, y) for x, y, r in ends if r == reason]
        for p in to_px(at):
            marker(draw, p, shape, colour, 7)
        legend.append(((shape, colour), f"ended: {reason} ({len(at)})"))

    box_w, box_h = legend_size(legend)
    # the legend and the close-up go where they hide the least: the drive counts more than the road
    shown = np.vstack([to_px(track.points), *[traj_px] * 4])
    taken = []
    if drove and 2.0 * max(half) > 200.0:  # a long track: a close-up where the drive was worst
        side = int(0.36 * min(plot_w, plot_h))
        k = int(np.argmax(np.abs(cte))) if coloured else len(trajectory) // 2
        zoom_centre = trajectory[k, :2]
        (c, r), = to_px(zoom_centre)
        s = ZOOM_SPAN / m / 2.0
        taken.append((c - s, r - s, 2 * s, 2 * s))
        at = corners(plot_w, plot_h, shown, taken)(side, side)
        draw.rectangle([c - s, r - s, c + s, r + s], outline=(255, 255, 255), width=1)
        plot.paste(close_up(bank, slot, track, trajectory, marks, zoom_centre, side, coloured), at)
        taken.append((*at, side, side))
    draw_legend(draw, legend, corners(plot_w, plot_h, shown, taken)(box_w, box_h), box_w, box_h)

    height = TOP + plot_h + BOTTOM
    canvas = Image.new("RGB", (width, height), (255, 255, 255))
    canvas.paste(plot, (LEFT, TOP))
    pen = ImageDraw.Draw(canvas)
    pen.rectangle([LEFT - 1, TOP - 1, LEFT + plot_w, TOP + plot_h], outline=TEXT, width=1)
    for v in nice_ticks(x_lo, x_lo + plot_w * m):
        x = LEFT + (v - x_lo) / m
        pen.line([x, TOP + plot_h, x, TOP + plot_h + 5], fill=TEXT)
        pen.text((x, TOP + plot_h + 7), label(v), fill=TEXT, font=font(12), anchor="mt")
    for v in nice_ticks(y_hi - plot_h * m, y_hi):
        y = TOP + (y_hi - v) / m
        pen.line([LEFT - 6, y, LEFT - 1, y], fill=TEXT)
        pen.text((LEFT - 8, y), label(v), fill=TEXT, font=font(12), anchor="rm")
    pen.text((LEFT + plot_w / 2, height - 8), "x (m)", fill=TEXT, font=font(13), anchor="md")
    vertical_text(canvas, "y (m)", (10, TOP + plot_h // 2), font(13))
    lanes = f"{track.lanes} lane{'s' if track.lanes > 1 else ''} of {track.lane_width:.1f} m"
    pen.text((LEFT + plot_w / 2, TOP / 2), title or f"{track.style} seed {track.seed}: {track.length:.0f} m, {lanes}"
             + (", walls" if track.walls else ""), fill=TEXT, font=font(15), anchor="mm")
    if coloured:
        colour_bar(canvas, vmax, (LEFT + plot_w + 22, TOP + int(0.15 * plot_h)), (18, int(0.7 * plot_h)))
    if pixels_out is not None and drove:
        pixels_out.extend(np.stack([TOP + np.rint(traj_px[:, 1]), LEFT + np.rint(traj_px[:, 0])], axis=1)
                          .astype(int).tolist())
    if path.suffix.lower() == ".pdf":
        with atomic_path(path) as tmp:
            canvas.save(tmp, format="PDF")
    else:
        atomic_write(path, png_bytes(np.asarray(canvas)))
    return path


def png_bytes(rgb: np.ndarray) -> bytes:
    """An RGB image as PNG: each row "Up"-filtered (its difference from the row above),
    zlib level 1. About a third of Pillow's time for the same pictures (Pillow tries five
    filters on every row), the file a few per cent larger."""
    h, w, _ = rgb.shape
    rows = rgb.reshape(h, w * 3)
    raw = np.empty((h, w * 3 + 1), dtype=np.uint8)
    raw[:, 0] = 2  # filter type Up
    raw[0, 1:] = rows[0]
    np.subtract(rows[1:], rows[:-1], out=raw[1:, 1:])  # uint8: modulo 256, as PNG defines it

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw.tobytes(), 1)) + chunk(b"IEND", b""))


def dashed(draw: ImageDraw.ImageDraw, px: np.ndarray, colour, on: float = 5.0, period: float = 8.0) -> None:
    """A dashed polyline through ``px`` ((column, row) points): ``on`` pixels of every ``period``."""
    if len(px) < 2:
        return
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(px, axis=0).T))])
    lit = np.concatenate([[False], (along % period) < on, [False]])
    starts = np.flatnonzero(lit[1:] & ~lit[:-1])  # each dash's first and last point
    ends = np.flatnonzero(lit[:-1] & ~lit[1:]) - 1
    for a, b in zip(starts, ends):
        if b > a:
            draw.line([tuple(p) for p in px[a:b + 1]], fill=colour, width=1)


def marker(draw: ImageDraw.ImageDraw, at, shape: str, colour, r: float, filled: bool = False) -> None:
    """A marker of radius ``r`` pixels centred on ``at`` (column, row): o circle, s square,
    D diamond, v triangle, * star, x cross; hollow unless ``filled``."""
    c, y = float(at[0]), float(at[1])
    fill = colour if filled else None
    if shape == "x":
        draw.line([c - r, y - r, c + r, y + r], fill=colour, width=2)
        draw.line([c - r, y + r, c + r, y - r], fill=colour, width=2)
    elif shape == "o":
        draw.ellipse([c - r, y - r, c + r, y + r], fill=fill, outline=colour, width=2)
    elif shape == "s":
        draw.rectangle([c - r, y - r, c + r, y + r], fill=fill, outline=colour, width=2)
    else:
        if shape == "D":
            pts = [(c, y - r), (c + r, y), (c, y + r), (c - r, y)]
        elif shape == "v":
            pts = [(c - r, y - 0.7 * r), (c + r, y - 0.7 * r), (c, y + r)]
        else:  # a five-pointed star
            pts = [(c + (r if k % 2 == 0 else 0.45 * r) * math.sin(k * math.pi / 5),
                    y - (r if k % 2 == 0 else 0.45 * r) * math.cos(k * math.pi / 5)) for k in range(10)]
        draw.polygon(pts, fill=fill, outline=colour, width=2)


def legend_size(entries) -> tuple[int, int]:
    widest = max(font(11).getlength(text) for _, text in entries)
    return int(widest) + 40, 8 + 17 * len(entries)


def draw_legend(draw: ImageDraw.ImageDraw, entries, at: tuple[int, int], w: int, h: int) -> None:
    x, y = at
    draw.rectangle([x, y, x + w, y + h], fill=(248, 248, 248), outline=(190, 190, 190))
    for k, ((glyph, colour), text) in enumerate(entries):
        cy = y + 12 + 17 * k
        if glyph == "dash":
            draw.line([x + 7, cy, x + 13, cy], fill=colour, width=1)
            draw.line([x + 17, cy, x + 23, cy], fill=colour, width=1)
        elif glyph == "line":
            draw.line([x + 6, cy, x + 24, cy], fill=colour, width=2)
        elif glyph == "dot":
            draw.ellipse([x + 13, cy - 2, x + 17, cy + 2], fill=colour)
        else:
            marker(draw, (x + 15, cy), glyph, colour, 5, filled=glyph in ("o", "s"))
        draw.text((x + 32, cy), text, fill=TEXT, font=font(11), anchor="lm")


def corners(plot_w: int, plot_h: int, points: np.ndarray, taken=()):
    """A chooser of the axes' corner (its top-left pixel) for a w x h box that covers the
    fewest ``points`` ((column, row) pixels) and, where a corner allows, none of the boxes
    ``taken`` ((x, y, w, h) each)."""
    pad = 6

    def choose(w: int, h: int) -> tuple[int, int]:
        options = [(pad, pad), (plot_w - w - pad, pad), (pad, plot_h - h - pad), (plot_w - w - pad, plot_h - h - pad)]

        def clear(o):
            return all(o[0] + w <= tx or o[0] >= tx + tw or o[1] + h <= ty or o[1] >= ty + th for tx, ty, tw, th in taken)

        return min([o for o in options if clear(o)] or options,
                   key=lambda o: int(((points[:, 0] >= o[0]) & (points[:, 0] <= o[0] + w)
                                      & (points[:, 1] >= o[1]) & (points[:, 1] <= o[1] + h)).sum()))

    return choose


def close_up(bank, slot, track, trajectory, marks, centre, side: int, coloured: bool) -> Image.Image:
    """A ``ZOOM_SPAN`` m square around ``centre``, ``side`` pixels, with the lane centre
    and the drive as a line, so the two can be told apart."""
    zmap = TrackMap(bank, slot, size=side, window=(*centre, ZOOM_SPAN))
    img = Image.fromarray(zmap.image)
    draw = ImageDraw.Draw(img)

    def to_px(xy):
        return pixels(xy, zmap.x0, zmap.y1, zmap.m)

    lane = track.lane_centre_points()
    dashed(draw, to_px(np.vstack([lane, lane[:1]]) if track.closed else lane), LANE_CENTRE, on=7.0, period=11.0)
    draw.line([tuple(p) for p in to_px(trajectory[:, :2])], fill=TRAIL, width=2)
    if marks is not None and len(marks):
        for p in to_px(marks[:, :2]):
            marker(draw, p, "x", INTERVENTION, 5)
    draw.multiline_text((6, 5), f"{ZOOM_SPAN:.0f} m close-up" + ("\nlargest |cte|" if coloured else ""),
                        fill=(255, 255, 255), font=font(11), spacing=2)
    draw.rectangle([0, 0, side - 1, side - 1], outline=TEXT, width=1)
    return img


def vertical_text(canvas: Image.Image, text: str, at: tuple[int, int], face) -> None:
    """``text`` written bottom to top, its left edge at ``at[0]``, centred on row ``at[1]``."""
    w, h = int(face.getlength(text)) + 2, face.size + 6
    strip = Image.new("L", (w, h), 0)
    ImageDraw.Draw(strip).text((1, 1), text, fill=255, font=face)
    strip = strip.rotate(90, expand=True)
    canvas.paste(Image.new("RGB", strip.size, TEXT), (at[0], at[1] - strip.size[1] // 2), strip)


def colour_bar(canvas: Image.Image, vmax: float, at: tuple[int, int], size: tuple[int, int]) -> None:
    """The |cte| colour bar: plasma from 0 (bottom) to ``vmax`` (top), ticked in metres."""
    (x, y), (w, h) = at, size
    ramp = plasma()[np.linspace(255, 0, h).astype(np.int64)]
    canvas.paste(Image.fromarray(np.ascontiguousarray(np.repeat(ramp[:, None, :], w, axis=1))), (x, y))
    pen = ImageDraw.Draw(canvas)
    pen.rectangle([x - 1, y - 1, x + w, y + h], outline=TEXT)
    for v in nice_ticks(0.0, vmax, about=5):
        ty = y + h - 1 - v / vmax * (h - 1)
        pen.line([x + w, ty, x + w + 4, ty], fill=TEXT)
        pen.text((x + w + 6, ty), f"{v:.2f}", fill=TEXT, font=font(11), anchor="lm")
    vertical_text(canvas, "|cte| (m)", (x + w + 46, y + h // 2), font(12))
