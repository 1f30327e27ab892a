"""``ghv.plot``: the dissertation's figure set (Figs. 7.5-7.9) for one or more solutions."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Optional, Sequence, Union

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from ghv._ghv import Solution

__all__ = ["plot", "PANELS"]

#: (history key, scale, axis label) of each panel, in order.
PANELS = (
    ("altitude_ft", 1e-3, "altitude (1000 ft)"),
    ("inertial_speed_ft_s", 1.0, "inertial speed (ft/s)"),
    ("alpha_deg", 1.0, "angle of attack (deg)"),
    ("qbar_psf", 1.0, "dynamic pressure (psf)"),
    ("weight_lb", 1e-3, "weight (1000 lb)"),
)


def plot(
    solutions: Union["Solution", Sequence["Solution"]],
    path: Union[str, "os.PathLike[str]", None] = None,
    labels: Optional[Sequence[str]] = None,
    *,
    title: Optional[str] = None,
    dpi: int = 100,
) -> "Figure":
    """Altitude, velocity, angle of attack, dynamic pressure and weight versus time.

    One panel each, every solution overlaid with a legend. ``labels`` default to the scenario
    names (or "case i"). Writes the figure when ``path`` is given (the format follows its
    extension: .png, .svg, .pdf, ...) and returns the matplotlib ``Figure``. Needs matplotlib
    (``pip install ghv[plot]``).
    """
    try:
        from matplotlib.figure import Figure
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("ghv.plot needs matplotlib: pip install 'ghv[plot]'") from e
    from ghv._ghv import Solution

    sols = [solutions] if isinstance(solutions, Solution) else list(solutions)
    if not sols:
        raise ValueError("ghv.plot needs at least one solution")
    for i, s in enumerate(sols):
        if not isinstance(s, Solution):
            raise TypeError(f"solutions[{i}] is a {type(s).__name__}, not a ghv.Solution")
    if labels is None:
        labels = [s.name or f"case {i + 1}" for i, s in enumerate(sols)]
    elif len(labels) != len(sols):
        raise ValueError(f"{len(labels)} labels for {len(sols)} solutions")

    fig = Figure(figsize=(9, 7.5), layout="constrained", dpi=dpi)
    axes = fig.subplots(3, 2, sharex=True).ravel()
    for s, label in zip(sols, labels):
        h = s.histories
        t = h["time_s"]
        for ax, (key, scale, _) in zip(axes, PANELS):
            ax.plot(t, h[key] * scale, label=label)
    for ax, (_, _, ylabel) in zip(axes, PANELS):
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    for ax in axes[3:5]:
        ax.set_xlabel("time (s)")
    legend_ax = axes[5]
    legend_ax.axis("off")
    handles, names = axes[0].get_legend_handles_labels()
    legend_ax.legend(handles, names, loc="center", frameon=False)
    for ax in axes[3:5]:
        ax.tick_params(labelbottom=True)
    fig.suptitle(title if title is not None else "fuel-optimal ascent")
    if path is not None:
        fig.savefig(os.fspath(path))
    return fig
