"""Line plots of a trajectory's actions and states as inline SVG (no JavaScript, no images)."""

from __future__ import annotations

from html import escape

import numpy as np

COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2")


MAX_POINTS = 1000  # per line: a page stays small whatever the trajectory's length
MAX_LINES = len(COLOURS)


def svg_lines(values: np.ndarray, labels: list[str], title: str, width: int = 520, height: int = 160) -> str:
    """One panel per column would waste space: all columns share the time axis, each scaled
    to the panel's height on its own (the legend gives each column's range). Long series
    are subsampled to ``MAX_POINTS``; at most ``MAX_LINES`` columns are drawn."""
    values = np.asarray(values, np.float64)
    if values.ndim != 2 or not values.size:
        return f"<p>{escape(title)}: nothing to plot</p>"
    n = len(values)
    if n > MAX_POINTS:
        values = values[np.linspace(0, n - 1, MAX_POINTS).round().astype(int)]
    values = values[:, :MAX_LINES]
    cols = values.shape[1]
    pad = 24
    xs = np.linspace(pad, width - pad, len(values)) if n > 1 else np.full(1, width / 2)
    lines, legend = [], []
    for col in range(cols):
        y = values[:, col]
        finite = np.isfinite(y)
        lo, hi = (float(y[finite].min()), float(y[finite].max())) if finite.any() else (0.0, 0.0)
        span = hi - lo or 1.0
        ys = height - pad - (np.nan_to_num(y, nan=lo) - lo) / span * (height - 2 * pad)
        points = " ".join(f"{x:.1f},{v:.1f}" for x, v in zip(xs, ys, strict=True))
        colour = COLOURS[col % len(COLOURS)]
        label = labels[col] if col < len(labels) else f"col{col}"
        lines.append(f'<polyline fill="none" stroke="{colour}" stroke-width="1.5" points="{points}"/>')
        legend.append(f'<tspan fill="{colour}">{escape(label)} [{lo:.3g}, {hi:.3g}]</tspan> ')
    return (f'<svg class="plot" role="img" aria-label="{escape(title)}" width="{width}" height="{height + 20}" '
            f'viewBox="0 0 {width} {height + 20}" xmlns="http://www.w3.org/2000/svg">'
            f'<rect x="0" y="0" width="{width}" height="{height}" fill="#fafafa" stroke="#ccc"/>'
            f'<text x="{pad}" y="14" font-size="12">{escape(title)} over {n} steps</text>'
            + "".join(lines)
            + f'<text x="4" y="{height + 14}" font-size="11">{"".join(legend)}</text></svg>')
