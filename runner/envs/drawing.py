"""`render_mode="rgb_array"`: the scenario figure's map (runner.report's style: obstacles and fence, the
waypoints, the track so far, the boat), as an (H, W, 3) uint8 image."""

from __future__ import annotations

import numpy as np

__all__ = ["draw_map"]


def draw_map(scenario, track_xy_m: np.ndarray, boat_xy_m: tuple[float, float] | None) -> np.ndarray:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, Polygon

    from runner.metrics import zones_of

    figure = Figure(figsize=(4, 4), dpi=80)
    canvas = FigureCanvasAgg(figure)  # its own canvas: no pyplot, no global backend
    axes = figure.add_subplot()
    for kind, inclusion, shape in zones_of(scenario):
        colour = "tab:blue" if inclusion else "tab:red"
        patch = (
            Circle((shape[0], shape[1]), shape[2], fill=not inclusion, alpha=0.4, color=colour)
            if kind == "circle"
            else Polygon(shape, closed=True, fill=not inclusion, alpha=0.4, color=colour)
        )
        axes.add_patch(patch)
    points = np.array([scenario.start_xy_m, *scenario.waypoints_xy_m])
    axes.plot(points[1:, 0], points[1:, 1], "k*", markersize=10)
    if len(track_xy_m):
        axes.plot(track_xy_m[:, 0], track_xy_m[:, 1], "-", color="tab:green")
    if boat_xy_m is not None:
        axes.plot([boat_xy_m[0]], [boat_xy_m[1]], "o", color="tab:orange")
    everything = np.vstack([points, track_xy_m.reshape(-1, 2)]) if len(track_xy_m) else points
    low, high = everything.min(axis=0) - 20.0, everything.max(axis=0) + 20.0
    axes.set_xlim(low[0], high[0])
    axes.set_ylim(low[1], high[1])
    axes.set_aspect("equal")
    axes.set_xlabel("East, m")
    axes.set_ylabel("North, m")
    axes.set_title(scenario.name, fontsize=9)
    figure.tight_layout()
    canvas.draw()
    image = np.asarray(canvas.buffer_rgba())[..., :3]
    return image.copy()
