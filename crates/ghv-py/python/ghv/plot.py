"""``ghv.plot``: the dissertation's figure set for solutions (Figs. 7.5-7.9) and simulated runs,
closed and open loop overlaid (Figs. 7.30-7.35)."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, List, Optional, Sequence, Union

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from ghv._ghv import SimResult, Solution

    Run = Union[Solution, SimResult]

__all__ = ["plot", "PANELS", "THROTTLE_PANEL"]

#: (history key, scale, axis label) of each panel, in order.
PANELS = (
    ("altitude_ft", 1e-3, "altitude (1000 ft)"),
    ("inertial_speed_ft_s", 1.0, "inertial speed (ft/s)"),
    ("alpha_deg", 1.0, "angle of attack (deg)"),
    ("qbar_psf", 1.0, "dynamic pressure (psf)"),
    ("weight_lb", 1e-3, "weight (1000 lb)"),
)

#: The sixth panel, drawn when a ``SimResult`` is among the runs (solutions have no throttle
#: history: the plan flies full throttle).
THROTTLE_PANEL = ("throttle", 1.0, "throttle phi_t")


def _default_label(run: "Run", i: int, simulated: bool) -> str:
    from ghv._ghv import SimResult

    base = run.name or f"case {i + 1}"
    if isinstance(run, SimResult):
        return f"{base} ({run.mode.replace('_', ' ')})"
    return f"{base} (plan)" if simulated else base


def plot(
    solutions: Union["Run", Sequence["Run"]],
    path: Union[str, "os.PathLike[str]", None] = None,
    labels: Optional[Sequence[str]] = None,
    *,
    title: Optional[str] = None,
    dpi: int = 100,
) -> "Figure":
    """Altitude, velocity, angle of attack, dynamic pressure and weight versus time.

    One panel each, every run overlaid with a legend. A run is a ``ghv.Solution`` (a plan) or a
    ``ghv.SimResult`` (a simulation), mixed freely: ``plot([res.plan, closed, open_])`` overlays
    the nominal plan and the closed- and open-loop flights of a scenario. When any run is a
    ``SimResult`` a sixth panel shows the throttle phi_t of the simulated runs; open-loop runs are
    dashed. ``labels`` default to the scenario names (or "case i"), with " (closed loop)" or
    " (open loop)" for simulations and, beside a simulation, " (plan)" for a solution. Writes the
    figure when ``path`` is given (the format follows its extension: .png, .svg, .pdf, ...) and
    returns the matplotlib ``Figure``. Needs matplotlib (``pip install ghv[plot]``).
    """
    try:
        from matplotlib.figure import Figure
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("ghv.plot needs matplotlib: pip install 'ghv[plot]'") from e
    from ghv._ghv import SimResult, Solution

    kinds = (Solution, SimResult)
    runs: List["Run"] = [solutions] if isinstance(solutions, kinds) else list(solutions)
    if not runs:
        raise ValueError("ghv.plot needs at least one solution or simulation")
    for i, s in enumerate(runs):
        if not isinstance(s, kinds):
            raise TypeError(
                f"solutions[{i}] is a {type(s).__name__}, not a ghv.Solution or ghv.SimResult"
            )
    simulated = any(isinstance(s, SimResult) for s in runs)
    if labels is None:
        labels = [_default_label(s, i, simulated) for i, s in enumerate(runs)]
    elif len(labels) != len(runs):
        raise ValueError(f"{len(labels)} labels for {len(runs)} solutions")
    panels = PANELS + ((THROTTLE_PANEL,) if simulated else ())

    # Panels two by two; the legend in the free cell (five panels) or a row of its own (six).
    rows = (len(panels) + 1) // 2
    ratios = [1.0] * rows
    if len(panels) % 2 == 0:
        rows += 1
        ratios.append(0.45)
    fig = Figure(figsize=(9, 2.5 * sum(ratios)), layout="constrained", dpi=dpi)
    grid = fig.add_gridspec(rows, 2, height_ratios=ratios)
    axes = []
    for i in range(len(panels)):
        share = axes[0] if axes else None
        axes.append(fig.add_subplot(grid[i // 2, i % 2], sharex=share))
    if len(panels) % 2 == 1:
        legend_ax = fig.add_subplot(grid[len(panels) // 2, 1])
    else:
        legend_ax = fig.add_subplot(grid[rows - 1, :])

    for j, (s, label) in enumerate(zip(runs, labels)):
        h = s.histories
        t = h["time_s"]
        style = "--" if isinstance(s, SimResult) and s.mode == "open_loop" else "-"
        for ax, (key, scale, _) in zip(axes, panels):
            if key in h:
                ax.plot(t, h[key] * scale, color=f"C{j % 10}", linestyle=style, label=label)
    for i, (ax, (_, _, ylabel)) in enumerate(zip(axes, panels)):
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        bottom = i + 2 >= len(panels)  # no panel below it
        ax.tick_params(labelbottom=bottom)
        if bottom:
            ax.set_xlabel("time (s)")
    legend_ax.axis("off")
    handles, names = axes[0].get_legend_handles_labels()
    legend_ax.legend(
        handles, names, loc="center", frameon=False, ncol=1 if len(panels) % 2 else 2
    )
    if title is None:
        title = "simulated ascent" if simulated else "fuel-optimal ascent"
    fig.suptitle(title)
    if path is not None:
        fig.savefig(os.fspath(path))
    return fig
