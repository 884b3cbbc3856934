"""rgb_array frames of a RoadRide episode: a side and a rear view, and the four dampers.

Drawn with matplotlib's Agg canvas (no display needed). Vertical motion is
exaggerated (``VERTICAL_GAIN``) so that centimetre road roughness is visible.
"""

from __future__ import annotations

import numpy as np

from roadenv.envs import core as ec
from roadenv.envs.config import RideConfig
from roadenv.road.lookup import track_profile
from roadenv.vehicle import core as vc

VERTICAL_GAIN = 10.0  # drawn heights are this many times the real ones
WINDOW_M = 12.0  # road shown in the side view [m]


class RideRenderer:
    """Draws env ``b`` of a :class:`~roadenv.envs.core.RideCore` into an RGB array."""

    def __init__(self, config: RideConfig, width: int = 640, height: int = 360) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.config = config
        dpi = 80
        self.fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
        self.canvas = FigureCanvasAgg(self.fig)
        grid = self.fig.add_gridspec(2, 3, height_ratios=[3, 1])
        self.ax_side = self.fig.add_subplot(grid[0, :2])
        self.ax_rear = self.fig.add_subplot(grid[0, 2])
        self.ax_damp = self.fig.add_subplot(grid[1, :])

    def draw(self, core: ec.RideCore, b: int) -> np.ndarray:
        """The current frame of env ``b``: uint8 array (height, width, 3)."""
        cfg = self.config
        veh = cfg.vehicle
        g = VERTICAL_GAIN
        x_front = float(core.pos[b, 0])
        lf, lr = veh.cg_to_front_axle, veh.cg_to_rear_axle
        a = veh.half_track
        s = core.state[b]
        out = core.out[b]
        road = core.road[b]

        # Side view (left side): road, wheels, body.
        ax = self.ax_side
        ax.clear()
        xs = np.linspace(x_front - WINDOW_M + 3.0, x_front + 3.0, 400)
        ax.plot(xs - x_front, g * track_profile(road[0], cfg.road_dx, xs), color="0.3", lw=1.5)
        wheel_x = np.array([0.0, -(lf + lr)])
        wheel_z = g * s[[vc.STATE_WHEEL, vc.STATE_WHEEL + 2]] + 0.33
        for wx, wz in zip(wheel_x, wheel_z, strict=True):
            ax.add_patch(_circle(wx, wz, 0.33, "0.15"))
        body_x = np.array([0.6, -(lf + lr) - 0.8])  # body ends, front axle at 0
        pitch = s[vc.STATE_PITCH]
        # Height of the body at a point (x + l_f) ahead of the c.o.g.: z - pitch (x + l_f), eq. (21).
        corner_z = 1.0 + g * (s[vc.STATE_HEAVE] - pitch * (body_x + lf))
        ax.fill(
            [body_x[0], body_x[1], body_x[1], body_x[0]],
            [corner_z[0], corner_z[1], corner_z[1] + 0.7, corner_z[0] + 0.7],
            color="tab:blue",
            alpha=0.8,
        )
        ax.set_xlim(-WINDOW_M + 3.0, 3.0)
        ax.set_ylim(-1.0, 2.4)
        ax.set_aspect("equal", adjustable="box")
        ax.set_title(
            f"side view  t = {core.counters[b, ec.K_STEP] * cfg.dt:5.2f} s  "
            f"v = {core.pos[b, 1] * 3.6:.0f} km/h  (heights x{g:g})",
            fontsize=9,
        )
        ax.set_yticks([])
        # Rear view: both tracks under the rear axle, body rolled.
        ax = self.ax_rear
        ax.clear()
        ys = np.array([a, -a])
        zr = out[vc.OUT_ROAD + 2 : vc.OUT_ROAD + 4]
        ax.plot(ys, g * zr, "o-", color="0.3")
        roll = s[vc.STATE_ROLL]
        zb = g * (s[vc.STATE_HEAVE] + ys * roll) + 1.0
        ax.fill(
            [ys[0], ys[1], ys[1], ys[0]],
            [zb[0], zb[1], zb[1] + 0.7, zb[0] + 0.7],
            color="tab:blue",
            alpha=0.8,
        )
        for y, z in zip(ys, g * s[[vc.STATE_WHEEL + 2, vc.STATE_WHEEL + 3]] + 0.33, strict=True):
            ax.add_patch(_circle(y, z, 0.33, "0.15"))
        ax.set_xlim(1.4, -1.4)  # seen from behind: left on the left
        ax.set_ylim(-1.0, 2.4)
        ax.set_aspect("equal", adjustable="box")
        ax.set_title(f"rear view  roll {np.degrees(roll):+.2f} deg", fontsize=9)
        ax.set_yticks([])
        # Damper coefficients.
        ax = self.ax_damp
        ax.clear()
        c = core.c_act[b]
        ax.barh(["FL", "FR", "RL", "RR"], c, color="tab:orange")
        ax.set_xlim(0.0, veh.c_max * 1.05)
        ax.axvline(veh.c_min, color="0.5", lw=0.8)
        ax.set_xlabel("damper coefficient [N s/m]", fontsize=8)
        ax.tick_params(labelsize=7)
        self.fig.tight_layout()
        self.canvas.draw()
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        self.fig.clear()


def _circle(x: float, z: float, r: float, color: str):  # type: ignore[no-untyped-def]
    from matplotlib.patches import Circle

    return Circle((x, z), r, color=color)
