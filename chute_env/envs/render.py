"""rgb_array rendering of a descent: a top view and a side view, drawn with Matplotlib's Agg canvas."""

from __future__ import annotations

import numpy as np


def render_rgb(trail_u: np.ndarray, target_xy: np.ndarray, z_ground: float, radius_m: float,
               size_px: tuple[int, int] = (800, 400)) -> np.ndarray:
    """RGB image (H, W, 3) uint8: top view (east/north, target with success and 100 m rings) and side view
    (horizontal distance to the target against height above ground)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(size_px[0] / 100, size_px[1] / 100), dpi=100)
    canvas = FigureCanvasAgg(fig)
    top, side = fig.subplots(1, 2)
    d = trail_u[:, :2] - target_xy
    top.plot(d[:, 0], d[:, 1], "b-", lw=1)
    top.plot(d[-1, 0], d[-1, 1], "bo", ms=4)
    for r, style in ((radius_m, "g--"), (100.0, "r:")):
        a = np.linspace(0, 2 * np.pi, 100)
        top.plot(r * np.cos(a), r * np.sin(a), style, lw=1)
    top.plot(0, 0, "k+", ms=10)
    top.set_aspect("equal", adjustable="datalim")
    top.set_xlabel("east of target (m)")
    top.set_ylabel("north of target (m)")
    top.set_title("top view")
    side.plot(np.linalg.norm(d, axis=1), trail_u[:, 2] - z_ground, "b-", lw=1)
    side.axhline(0.0, color="k", lw=1)
    side.set_xlabel("distance to target (m)")
    side.set_ylabel("height above ground (m)")
    side.set_title("side view")
    fig.tight_layout()
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()
