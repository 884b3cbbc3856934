"""rgb_array frames of a RoadRide episode: a side and a rear view, and the four dampers.

Drawn with matplotlib's Agg canvas (no display needed). Vertical motion is
exaggerated (``VERTICAL_GAIN``) so that centimetre road roughness is visible; every
axis carries its quantity and unit.

Speed: the figure, its axes, labels and ticks are drawn once, when the renderer is
made, and kept as a background image. Each frame restores that background and draws
only the moving artists (road line, wheels, body, damper bars, the three title lines)
after updating their data (matplotlib's blitting), about 10x faster than redrawing the
figure. ``benchmarks/bench_render.py`` measures a whole recorded episode.

One frame is drawn per control step, so the env's ``metadata["render_fps"]`` is its
control rate and a video recorded with ``gymnasium.wrappers.RecordVideo`` plays in real
time.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from roadenv.envs import core as ec
from roadenv.envs.config import RideConfig
from roadenv.road.lookup import track_profile
from roadenv.vehicle import core as vc

VERTICAL_GAIN = 10.0  # drawn heights are this many times the real ones
WINDOW_M = 12.0  # road shown in the side view [m]
AHEAD_M = 3.0  # of it, ahead of the front axle [m]
N_ROAD_POINTS = 400  # points of the road line in the side view
WHEEL_RADIUS = 0.33  # drawn wheel radius [m]
BODY_HEIGHT = 0.7  # drawn body height [m]
BODY_BASE = 1.0  # drawn height of the body's underside at rest [m]


class RideRenderer:
    """Draws env ``b`` of a :class:`~roadenv.envs.core.RideCore` into an RGB array."""

    def __init__(self, config: RideConfig, width: int = 640, height: int = 360) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.patches import Circle, Polygon

        self.config = config
        veh = config.vehicle
        dpi = 80
        self.fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
        self.canvas = FigureCanvasAgg(self.fig)
        grid = self.fig.add_gridspec(2, 3, height_ratios=[3, 1])
        self.ax_side = self.fig.add_subplot(grid[0, :2])
        self.ax_rear = self.fig.add_subplot(grid[0, 2])
        self.ax_damp = self.fig.add_subplot(grid[1, :])
        g = VERTICAL_GAIN
        # --- static: limits, labels with units, ticks --------------------------------
        ax = self.ax_side
        ax.set_xlim(AHEAD_M - WINDOW_M, AHEAD_M)
        ax.set_ylim(-1.0, 2.4)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("distance from the front axle [m]", fontsize=7)
        ax.set_ylabel(f"height [m], motion x{g:g}", fontsize=7)
        ax = self.ax_rear
        ax.set_xlim(1.4, -1.4)  # seen from behind: left on the left
        ax.set_ylim(-1.0, 2.4)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("lateral position [m], + left", fontsize=7)
        ax.set_ylabel(f"height [m], motion x{g:g}", fontsize=7)
        ax = self.ax_damp
        ax.set_xlim(0.0, veh.c_max * 1.05)
        ax.axvline(veh.c_min, color="0.5", lw=0.8)
        ax.set_xlabel("damper coefficient [N s/m]", fontsize=7)
        ax.set_ylabel("damper", fontsize=7)
        for a in (self.ax_side, self.ax_rear, self.ax_damp):
            a.tick_params(labelsize=7)
        # --- moving artists (drawn per frame) -----------------------------------------
        self._x_rel = np.linspace(AHEAD_M - WINDOW_M, AHEAD_M, N_ROAD_POINTS)
        (self._road,) = self.ax_side.plot(self._x_rel, np.zeros(N_ROAD_POINTS), color="0.3", lw=1.5)
        self._wheel_x = np.array([0.0, -(veh.cg_to_front_axle + veh.cg_to_rear_axle)])
        self._side_wheels = [
            Circle((x, WHEEL_RADIUS), WHEEL_RADIUS, color="0.15") for x in self._wheel_x
        ]
        for patch in self._side_wheels:
            self.ax_side.add_patch(patch)
        self._body_x = np.array([0.6, self._wheel_x[1] - 0.8])  # body ends, front axle at 0
        self._side_body = Polygon(np.zeros((4, 2)), closed=True, color="tab:blue", alpha=0.8)
        self.ax_side.add_patch(self._side_body)
        self._ys = np.array([veh.half_track, -veh.half_track])
        (self._rear_road,) = self.ax_rear.plot(self._ys, np.zeros(2), "o-", color="0.3")
        self._rear_body = Polygon(np.zeros((4, 2)), closed=True, color="tab:blue", alpha=0.8)
        self.ax_rear.add_patch(self._rear_body)
        self._rear_wheels = [
            Circle((y, WHEEL_RADIUS), WHEEL_RADIUS, color="0.15") for y in self._ys
        ]
        for patch in self._rear_wheels:
            self.ax_rear.add_patch(patch)
        bars = self.ax_damp.barh(["FL", "FR", "RL", "RR"], np.zeros(4), color="tab:orange")
        self._bars = list(bars.patches)
        self._side_title = self.ax_side.set_title(" ", fontsize=9)
        self._rear_title = self.ax_rear.set_title(" ", fontsize=9)
        self._moving: list[Any] = [
            self._road,
            *self._side_wheels,
            self._side_body,
            self._rear_road,
            self._rear_body,
            *self._rear_wheels,
            *self._bars,
            self._side_title,
            self._rear_title,
        ]
        for artist in self._moving:
            artist.set_animated(True)
        self.fig.tight_layout()
        self.canvas.draw()  # the static figure, once
        self._background = self.canvas.copy_from_bbox(self.fig.bbox)

    def draw(self, core: ec.RideCore, b: int) -> np.ndarray:
        """The current frame of env ``b``: uint8 array (height, width, 3)."""
        cfg = self.config
        veh = cfg.vehicle
        g = VERTICAL_GAIN
        x_front = float(core.pos[b, 0])
        lf = veh.cg_to_front_axle
        s = core.state[b]
        out = core.out[b]
        # Side view (left side): road, wheels, body.
        self._road.set_ydata(
            g * track_profile(core.road_row(b)[0], cfg.road_dx, x_front + self._x_rel)
        )
        wheel_z = g * s[[vc.STATE_WHEEL, vc.STATE_WHEEL + 2]] + WHEEL_RADIUS
        for patch, wx, wz in zip(self._side_wheels, self._wheel_x, wheel_z, strict=True):
            patch.set_center((wx, wz))
        pitch = s[vc.STATE_PITCH]
        # Height of the body at a point (x + l_f) ahead of the c.o.g.: z - pitch (x + l_f), eq. (21).
        zc = BODY_BASE + g * (s[vc.STATE_HEAVE] - pitch * (self._body_x + lf))
        self._side_body.set_xy(_quad(self._body_x, zc))
        # Rear view: both tracks under the rear axle, body rolled.
        self._rear_road.set_ydata(g * out[vc.OUT_ROAD + 2 : vc.OUT_ROAD + 4])
        roll = s[vc.STATE_ROLL]
        self._rear_body.set_xy(
            _quad(self._ys, g * (s[vc.STATE_HEAVE] + self._ys * roll) + BODY_BASE)
        )
        rear_z = g * s[[vc.STATE_WHEEL + 2, vc.STATE_WHEEL + 3]] + WHEEL_RADIUS
        for patch, y, z in zip(self._rear_wheels, self._ys, rear_z, strict=True):
            patch.set_center((y, z))
        # Damper coefficients.
        for bar, c in zip(self._bars, core.c_act[b], strict=True):
            bar.set_width(float(c))
        self._side_title.set_text(
            f"side view  t = {core.counters[b, ec.K_STEP] * cfg.dt:5.2f} s  "
            f"v = {core.pos[b, 1] * 3.6:.0f} km/h"
        )
        self._rear_title.set_text(f"rear view  roll {np.degrees(roll):+.2f} deg")
        self.canvas.restore_region(self._background)
        for artist in self._moving:
            artist.axes.draw_artist(artist)
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        self.fig.clear()


def _quad(x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Corners of a body outline of height BODY_HEIGHT over the two points (x_i, z_i)."""
    return np.array(
        [[x[0], z[0]], [x[1], z[1]], [x[1], z[1] + BODY_HEIGHT], [x[0], z[0] + BODY_HEIGHT]]
    )
