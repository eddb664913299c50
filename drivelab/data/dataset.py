"""Torch datasets over driving logs, with an on-disk decoded cache.

:class:`Preprocess` is the deterministic part (crop, resize; normalisation happens on
the tensor) that a trained driver applies to live frames too. :class:`DecodedCache`
decodes every image of a log once, preprocesses it and stores the result as one uint8
memmap, so later epochs (and later runs on the same data) decode no JPEGs.

:class:`DrivingDataset` yields ``(inputs, target)``: one sample per (row, camera used),
side cameras with the steering correction, optional frame memory (n frames m rows
apart within the same recording, stacked on channels), optional augmentation drawn from
a generator keyed by (seed, epoch, index), and targets steering or (steering, throttle).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from .images import decode
from .log import DrivingLog
from ..drivers.preprocess import SIDE_CORRECTION, Preprocess
from .transforms import Augment
from ..files import atomic_path


class DecodedCache:
    """Every image a log names, decoded and preprocessed once, as an (M, h, w, 3) memmap.

    The cache file's name is a hash of the image paths, their sizes and modification
    times and the preprocessing, so a changed dataset is never served stale.
    """

    def __init__(self, log: DrivingLog, cameras, pre: Preprocess, cache_dir: str | Path, progress=None):
        paths = sorted({p for c in cameras for p in log.paths[c] if p})
        self.index = {p: i for i, p in enumerate(paths)}
        h = hashlib.sha224(json.dumps(pre.to_dict()).encode())
        for p in paths:
            st = os.stat(p)
            h.update(f"{p}|{st.st_size}|{st.st_mtime_ns}\n".encode())
        cache_dir = Path(cache_dir)
        cache_dir.mkdir(parents=True, exist_ok=True)
        self.path = cache_dir / f"decoded_{h.hexdigest()[:20]}_{pre.shape[0]}x{pre.shape[1]}.u8"
        shape = (max(len(paths), 1), *pre.shape, 3)
        self.built = False
        if not self.path.is_file():
            with atomic_path(self.path) as tmp:
                mm = np.lib.format.open_memmap(tmp, mode="w+", dtype=np.uint8, shape=shape)
                for k in range(0, len(paths), 64):  # resizing a batch costs about a fifth of one-by-one
                    batch = [decode(p) for p in paths[k:k + 64]]
                    if len({b.shape for b in batch}) == 1:
                        mm[k:k + len(batch)] = pre(np.stack(batch))
                    else:  # recordings of several frame sizes combined
                        mm[k:k + len(batch)] = np.stack([pre(b) for b in batch])
                    if progress is not None:
                        progress(len(batch))
                mm.flush()
                del mm
            self.built = True
        self.images = np.load(self.path, mmap_mode="r")

    def __len__(self) -> int:
        return len(self.index)

    def get(self, path: str) -> np.ndarray:
        return self.images[self.index[path]]


class DrivingDataset(Dataset):
    def __init__(self, log: DrivingLog, pre: Preprocess, cameras=("center",), cache: DecodedCache | None = None,
                 cache_dir: str | Path | None = None, augment: Augment | None = None, seed: int = 0,
                 targets: str = "steering", side_correction: float = SIDE_CORRECTION,
                 memory: tuple[int, int] = (1, 1), rows: np.ndarray | None = None, inputs: str = "image"):
        for c in cameras:
            if c not in log.paths or (log.paths[c] == "").all():
                raise ValueError(f"the data has no {c} camera images (it has: {', '.join(log.cameras)})")
        if targets not in ("steering", "steering_throttle"):
            raise ValueError(f"targets {targets!r}: expected steering or steering_throttle")
        self.log, self.pre, self.cameras, self.augment, self.seed = log, pre, tuple(cameras), augment, seed
        self.targets, self.side_correction, self.inputs = targets, side_correction, inputs
        self.memory = (int(memory[0]), int(memory[1]))
        self.cache = cache if cache is not None else (
            DecodedCache(log, self.cameras, pre, cache_dir) if cache_dir is not None else None)
        rows = np.arange(len(log)) if rows is None else np.asarray(rows)
        # one sample per (row, camera) where the row has that camera's image
        self.samples = np.array([(r, k) for k, c in enumerate(self.cameras) for r in rows if log.paths[c][r]],
                                dtype=np.int64).reshape(-1, 2)
        self.epoch = 0
        self._row_of = self._frame_index()

    def _frame_index(self) -> dict:
        """(drive, position in the drive) -> row, and each row's position (rows, not steps,
        so frame memory means the same with ``--every k`` recordings)."""
        drives = self.log.drives
        order = np.lexsort((self.log.frame, drives))
        pos = np.empty(len(order), dtype=np.int64)
        start = 0
        for k in range(1, len(order) + 1):
            if k == len(order) or drives[order[k]] != drives[order[start]]:
                pos[order[start:k]] = np.arange(k - start)
                start = k
        self._pos = pos
        return {(int(drives[i]), int(pos[i])): int(i) for i in range(len(pos))}

    def set_epoch(self, epoch: int) -> None:
        """Augmentations depend on (seed, epoch, index): call once per epoch."""
        self.epoch = epoch

    def __len__(self) -> int:
        return len(self.samples)

    def image(self, row: int, camera: str) -> np.ndarray:
        path = self.log.paths[camera][row]
        return self.cache.get(path) if self.cache is not None else self.pre(decode(path))

    def label(self, row: int, cam_index: int) -> tuple[float, float]:
        cam = self.cameras[cam_index]
        steer = float(self.log.steering[row])
        steer += self.side_correction if cam == "left" else -self.side_correction if cam == "right" else 0.0
        return float(np.clip(steer, -1.0, 1.0)), float(self.log.throttle[row])

    def frames(self, row: int, camera: str) -> np.ndarray:
        """The row's image, with memory: n frames m rows apart (oldest first) on channels."""
        n, m = self.memory
        if n == 1:
            return self.image(row, camera)
        rec, fr = int(self.log.drives[row]), int(self._pos[row])
        stack = []
        for k in range(n - 1, -1, -1):
            r = self._row_of.get((rec, max(fr - k * m, 0)), row)
            stack.append(self.image(r, camera))
        return np.concatenate(stack, axis=-1)

    def __getitem__(self, i: int):
        row, cam_index = (int(x) for x in self.samples[i])
        img = self.frames(row, self.cameras[cam_index])
        steer, throttle = self.label(row, cam_index)
        if self.augment is not None:
            rng = np.random.default_rng([self.seed, self.epoch, i])
            img, steer = self.augment(img, steer, rng)
        # scaled in numpy: the same float32 values as torch's div_/sub_, without torch's thread pool,
        # which makes each small op wait for a busy core on a loaded machine (4 ms an image, measured)
        x = torch.from_numpy(img.astype(np.float32) / np.float32(127.5) - np.float32(1.0)).permute(2, 0, 1)
        y = torch.tensor([steer] if self.targets == "steering" else [steer, throttle], dtype=torch.float32)
        if self.inputs == "image_vector":
            prev = self._previous(row)
            return (x, torch.tensor(prev, dtype=torch.float32)), y
        return (x,), y

    def _previous(self, row: int) -> list[float]:
        """The previous car state (steering, throttle) - the CNN+MLP's numeric input."""
        rec, fr = int(self.log.drives[row]), int(self._pos[row])
        r = self._row_of.get((rec, fr - 1), row)
        return [float(self.log.steering[r]), float(self.log.throttle[r])]
