"""rgb_array frames: the camera view beside a top-down map with the trajectory so far."""

from __future__ import annotations

import numpy as np

from ..sim import camera as cam
from ..sim import world as W
from ..sim.topdown import TrackMap

VIEW_SHAPE = (240, 320)  # H x W of the camera view in rendered frames


class FrameRenderer:
    """Keeps one car's trajectory and draws frames of shape (240, 560, 3)."""

    def __init__(self, core, car: int = 0, map_size: int = 240):
        self.core, self.car, self.map_size = core, car, map_size
        self.spec = cam.CameraSpec(shape=VIEW_SHAPE)
        self._map: TrackMap | None = None
        self._map_slot = -1
        self._xy = np.zeros((1024, 2))  # the trajectory so far: a growing buffer, not a list per frame
        self.steps = 0
        self.interventions: list[tuple[float, float]] = []

    @property
    def trajectory(self) -> np.ndarray:
        return self._xy[:self.steps]

    def reset(self) -> None:
        self.steps = 0
        self.interventions = []
        self.record()

    def record(self) -> None:
        st = self.core.world.state
        xy = (float(st[W.X, self.car]), float(st[W.Y, self.car]))
        if self.core.world.events[W.E_INTERVENED, self.car]:
            self.interventions.append(xy)
        if self.steps == len(self._xy):
            self._xy = np.concatenate([self._xy, np.zeros_like(self._xy)])
        self._xy[self.steps] = xy
        self.steps += 1

    def frame(self) -> np.ndarray:
        world = self.core.world
        slot = int(world.slots[self.car])
        if slot != self._map_slot:
            self._map = TrackMap(world.bank, slot, self.map_size)
            self._map_slot = slot
        view = cam.render(world, self.spec, ("center",), self.core.palette, cars=[self.car])[0, 0]
        st = world.state
        top = self._map.draw(self.trajectory,
                             car_xy=(st[W.X, self.car], st[W.Y, self.car]), car_yaw=st[W.YAW, self.car],
                             marks=np.array(self.interventions).reshape(-1, 2))
        return np.concatenate([view, top], axis=1)
