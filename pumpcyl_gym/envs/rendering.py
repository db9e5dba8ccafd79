"""Rendering: the arm (or bench) with the cylinder at its extension, chamber pressures and the reference.

``rgb_array`` frames are drawn with matplotlib (Agg); ``human`` shows them in a pygame window.
"""
from __future__ import annotations

import numpy as np

from ..circuits import layout as L

HISTORY = 400  # samples of the reference/position trace shown


class Renderer:
    def __init__(self, env):
        import matplotlib
        matplotlib.use("Agg", force=False)
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        self.env = env
        self.fig = Figure(figsize=(8, 4.5), dpi=80)
        self.canvas = FigureCanvasAgg(self.fig)
        self.window = None
        self.trace_t, self.trace_x, self.trace_ref = [], [], []

    def frame(self) -> np.ndarray:
        env = self.env
        y = env.system.y
        t, stroke = env._k * env.dt, env.params.cylinder.stroke
        if self.trace_t and t < self.trace_t[-1]:
            self.trace_t, self.trace_x, self.trace_ref = [], [], []
        self.trace_t.append(t)
        self.trace_x.append(y[L.X] * 1e3)
        self.trace_ref.append(env._x_ref[env._k] * 1e3)
        del self.trace_t[:-HISTORY], self.trace_x[:-HISTORY], self.trace_ref[:-HISTORY]

        fig = self.fig
        fig.clf()
        ax = fig.add_axes([0.03, 0.08, 0.5, 0.86])
        geo = env.mechanism.geometry()
        if geo["kind"] == "excavator":
            ax.plot(*zip(*geo["boom"]), color="#d9a400", lw=7, solid_capstyle="round")
            ax.plot(*zip(*geo["arm"]), color="#e0b000", lw=6, solid_capstyle="round")
            ax.plot(*zip(*geo["bucket"]), color="#555555", lw=6, solid_capstyle="round")
            (cx, cy), (rx, ry) = geo["cylinder"]
            frac = min(max(y[L.X] / stroke, 0.0), 1.0)
            ax.plot([cx, rx], [cy, ry], color="#888888", lw=3)
            barrel_len = 0.55
            ax.plot([cx, cx + barrel_len * (rx - cx)], [cy, cy + barrel_len * (ry - cy)], color="#2b6cb0", lw=8)
            ax.plot([0, 0], [0, -0.6], color="k", lw=3)
            ax.set_xlim(-0.6, 3.0)
            ax.set_ylim(-1.2, 1.8)
            ax.set_title(f"{env.circuit}  t = {t:5.2f} s   x = {y[L.X] * 1e3:5.1f} mm ({frac:4.0%})", fontsize=10)
        else:
            x = y[L.X]
            ax.add_patch(_rect(0.0, -0.05, 0.5, 0.1, "#2b6cb0"))
            ax.plot([0.1, 0.1 + 0.4 + x], [0, 0], color="#888888", lw=4)
            ax.add_patch(_rect(0.5 + x, -0.1, 0.2, 0.2, "#555555"))
            ax.set_xlim(-0.1, 1.3)
            ax.set_ylim(-0.5, 0.5)
            ax.set_title(f"{env.circuit} bench  t = {t:5.2f} s   x = {x * 1e3:5.1f} mm", fontsize=10)
        ax.set_aspect("equal")
        ax.axis("off")

        axp = fig.add_axes([0.60, 0.58, 0.36, 0.34])
        vals = [y[L.PA] / 1e5, y[L.PB] / 1e5, y[L.PACC] / 1e5]
        axp.barh(["p_A", "p_B", "p_acc"], vals, color=["#c53030", "#2f855a", "#805ad5"])
        axp.set_xlim(0, max(50.0, 1.1 * max(vals)))
        axp.set_xlabel("bar (abs)", fontsize=8)
        axp.tick_params(labelsize=8)

        axr = fig.add_axes([0.60, 0.12, 0.36, 0.34])
        axr.plot(self.trace_t, self.trace_ref, "k--", lw=1, label="x_ref")
        axr.plot(self.trace_t, self.trace_x, "C0", lw=1.5, label="x")
        axr.set_ylim(-10, stroke * 1e3 + 10)
        axr.set_xlabel("t [s]", fontsize=8)
        axr.set_ylabel("mm", fontsize=8)
        axr.tick_params(labelsize=8)
        axr.legend(fontsize=7, loc="upper right")
        self.canvas.draw()
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()

    def show(self, frame: np.ndarray):
        try:
            import pygame
        except ImportError as exc:
            raise ImportError("render_mode='human' needs pygame: pip install 'pumpcyl-gym[render]'") from exc
        if self.window is None:
            pygame.init()
            self.window = pygame.display.set_mode((frame.shape[1], frame.shape[0]))
            pygame.display.set_caption("pumpcyl-gym")
        pygame.event.pump()
        surf = pygame.surfarray.make_surface(np.transpose(frame, (1, 0, 2)))
        self.window.blit(surf, (0, 0))
        pygame.display.flip()

    def close(self):
        if self.window is not None:
            import pygame
            pygame.display.quit()
            self.window = None


def _rect(x, y, w, h, color):
    from matplotlib.patches import Rectangle
    return Rectangle((x, y), w, h, color=color)
