"""A human at the keyboard or a joystick, through a pygame window (extra ``human``).

Keyboard: left / right arrows (or A / D) steer, up (W) accelerates, down (S) brakes
and reverses; the steering follows the keys at ``steer_rate`` per second and springs
back when they are released, as a gamepad stick would. A joystick, if one is plugged
in, is read instead: axis 0 steers, axis 1 (pushed forward) is throttle. Esc or closing
the window ends the drive (a recording keeps every row written so far).

Takeover (gated DAgger, HG-DAgger): while Space (or joystick button 0) is held,
:attr:`takeover` is True and the human's commands drive the car instead of the learner's.

The window paces the drive at the simulator's clock (20 steps a second) so a person can
follow it; ``realtime=False`` runs as fast as the simulator does.

The window shows the camera (scaled up) and the speed. Key state is kept from the
event queue, so the driver also works with injected events and no display
(``SDL_VIDEODRIVER=dummy``), which is how it is tested.
"""

from __future__ import annotations

import numpy as np

from ..sim.vehicle import DT
from .base import StopDriving

LEFT_KEYS, RIGHT_KEYS, UP_KEYS, DOWN_KEYS = ("left", "a"), ("right", "d"), ("up", "w"), ("down", "s")
TAKEOVER_KEYS = ("space",)


class HumanDriver:
    uses_privileged = False
    action_mode = "continuous"

    def __init__(self, scale: int = 2, steer_rate: float = 3.0, joystick: bool = True, realtime: bool = True):
        try:
            import pygame
        except ImportError:
            raise RuntimeError("the human driver needs pygame: pip install 'drivelab[human]'") from None
        self.pg = pygame
        pygame.init()
        self.scale, self.steer_rate = scale, steer_rate
        self.keys: set[str] = set()
        self.steer = 0.0
        self.stick = None
        if joystick:
            pygame.joystick.init()
            if pygame.joystick.get_count():
                self.stick = pygame.joystick.Joystick(0)
                self.stick.init()
        self.screen = None
        self.font = None
        self.clock = pygame.time.Clock() if realtime else None

    def reset(self, n: int) -> None:
        if n != 1:
            raise ValueError(f"a human drives one car, not {n}")
        self.steer = 0.0

    def poll(self) -> None:
        pg = self.pg
        for ev in pg.event.get():
            if ev.type == pg.QUIT or (ev.type == pg.KEYDOWN and ev.key == pg.K_ESCAPE):
                raise StopDriving("the driver stopped")
            if ev.type in (pg.KEYDOWN, pg.KEYUP):
                name = pg.key.name(ev.key)
                (self.keys.add if ev.type == pg.KEYDOWN else self.keys.discard)(name)

    @property
    def takeover(self) -> bool:
        """True while the human holds the takeover key (Space) or joystick button 0."""
        if self.stick is not None and self.stick.get_numbuttons() and self.stick.get_button(0):
            return True
        return any(k in self.keys for k in TAKEOVER_KEYS)

    def act(self, obs, state=None) -> np.ndarray:
        self.poll()
        if self.stick is not None:
            steer = float(self.stick.get_axis(0))
            throttle = -float(self.stick.get_axis(1)) if self.stick.get_numaxes() > 1 else 0.0
        else:
            target = float(any(k in self.keys for k in RIGHT_KEYS)) - float(any(k in self.keys for k in LEFT_KEYS))
            step = self.steer_rate * DT
            self.steer += float(np.clip(target - self.steer, -step, step))
            steer = self.steer
            throttle = float(any(k in self.keys for k in UP_KEYS)) - float(any(k in self.keys for k in DOWN_KEYS))
        return np.array([[np.clip(steer, -1, 1), np.clip(throttle, -1, 1)]], dtype=np.float32)

    def show(self, obs, info) -> None:
        """Draw the camera frame and the speed (the recorder calls this every step)."""
        pg = self.pg
        frame = obs if not isinstance(obs, dict) else obs.get("camera", obs.get("camera_center"))
        img = np.asarray(frame[0])
        h, w = img.shape[:2]
        if self.screen is None:
            self.screen = pg.display.set_mode((w * self.scale, h * self.scale + 24))
            pg.display.set_caption("drivelab - arrows/WASD to drive, Esc to stop")
            self.font = pg.font.Font(None, 22)
        surf = pg.surfarray.make_surface(np.ascontiguousarray(img.transpose(1, 0, 2)))
        self.screen.fill((20, 20, 20))
        self.screen.blit(pg.transform.scale(surf, (w * self.scale, h * self.scale)), (0, 0))
        speed = float(info["speed"][0]) if "speed" in info else 0.0
        label = f"{speed:5.1f} m/s   steer {self.steer:+.2f}" + ("   TAKEOVER" if self.takeover else "")
        self.screen.blit(self.font.render(label, True, (240, 240, 240)), (6, h * self.scale + 4))
        pg.display.flip()
        if self.clock is not None:
            self.clock.tick(1.0 / DT)

    def close(self) -> None:
        self.pg.display.quit()
