"""The ``ghv`` CLI from Python::

    python -m ghv solve [SCENARIO.toml] [--json] [--csv FILE] [--plot FILE]
    python -m ghv simulate [SCENARIO.toml] [--json] [--csv FILE] [--plot FILE] [--open-loop]
                           [--tail time|speed|track]

Exit codes as ``ghv``: of ``solve`` 0 converged, 1 the solve failed (reason on stderr); of
``simulate`` 0 the run completed (whether or not the targets are met), 1 it could not complete
(nominal plan failed, a model left its envelope); of both 2 invalid scenario or usage.
"""

from __future__ import annotations

import argparse
import sys
from typing import List, Optional

import ghv


def _summary(sc: "ghv.Scenario", s: "ghv.Solution") -> str:
    d = sc.to_dict()
    i, t = d["initial"], d["target"]
    lines = [
        f"ghv solve: {s.name or 'scenario'}",
        f"  initial   {i['altitude_ft']:>10.0f} ft  {i['speed_ft_s']:>8.0f} ft/s  "
        f"{i['weight_lb']:>9.0f} lb",
        f"  target    {t['altitude_ft']:>10.0f} ft  {t['speed_ft_s']:>8.0f} ft/s  "
        f"{t['inclination_deg']:>6.2f} deg incl  {t['flight_path_deg']:>6.2f} deg fpa",
        f"  {'status':<28} {s.status}",
    ]
    rows = [
        ("final time (s)", f"{s.final_time_s:.2f}"),
        ("final weight (lb)", f"{s.final_weight_lb:.1f}"),
        ("final altitude (ft)", f"{s.final_altitude_ft:.1f}"),
        ("final inertial speed (ft/s)", f"{s.final_inertial_speed_ft_s:.2f}"),
        ("final inclination (deg)", f"{s.final_inclination_deg:.4f}"),
        ("final flight path (deg)", f"{s.final_flight_path_deg:.4f}"),
        ("alpha min / max (deg)", f"{s.min_alpha_deg:.2f} / {s.max_alpha_deg:.2f}"),
        ("max bank (deg)", f"{s.max_bank_deg:.1f}"),
        ("max qbar (psf)", f"{s.max_qbar_psf:.0f}"),
        (
            "Newton iterations",
            f"{s.newton_iterations} ({s.continuation_steps} continuation steps, {s.start} start),"
            f" M = {s.intervals}, {s.solve_time_ms:.0f} ms",
        ),
    ]
    lines += [f"  {name:<28} {value}" for name, value in rows]
    return "\n".join(lines)


def _sim_summary(sc: "ghv.Scenario", r: "ghv.SimResult") -> str:
    t = sc.to_dict()["target"]
    lines = [
        f"ghv simulate ({r.mode}): {r.name or 'scenario'}",
        f"  target    {t['altitude_ft']:>10.0f} ft  {t['speed_ft_s']:>8.0f} ft/s  "
        f"{t['inclination_deg']:>6.2f} deg incl  {t['flight_path_deg']:>6.2f} deg fpa",
    ]
    rows = [
        ("targets met", f"{r.targets_met}"),
        ("final time (s)", f"{r.final_time_s:.2f} (plan {r.plan_final_time_s:.2f})"),
        ("final weight (lb)", f"{r.final_weight_lb:.1f} (plan {r.plan_final_weight_lb:.1f})"),
        ("final altitude (ft)", f"{r.final_altitude_ft:.1f} ({r.altitude_error_ft:+.1f})"),
        (
            "final inertial speed (ft/s)",
            f"{r.final_inertial_speed_ft_s:.2f} ({r.speed_error_ft_s:+.2f})",
        ),
        (
            "final inclination (deg)",
            f"{r.final_inclination_deg:.4f} ({r.inclination_error_deg:+.4f})",
        ),
        (
            "final flight path (deg)",
            f"{r.final_flight_path_deg:.4f} ({r.flight_path_error_deg:+.4f})",
        ),
        ("alpha min / max (deg)", f"{r.min_alpha_deg:.2f} / {r.max_alpha_deg:.2f}"),
        ("max qbar (psf)", f"{r.max_qbar_psf:.1f}"),
        ("min throttle phi_t / eta", f"{r.min_throttle:.3f} / {r.min_eta:.3f}"),
        (
            "re-plans",
            f"{r.replans} ({r.replan_failures} failed), median {r.replan_ms_median:.1f} ms,"
            f" p99 {r.replan_ms_p99:.1f} ms, max {r.replan_ms_max:.1f} ms",
        ),
    ]
    lines += [f"  {name:<28} {value}" for name, value in rows]
    return "\n".join(lines)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # usage errors exit 2, as the CLI
        self.print_usage(sys.stderr)
        print(f"ghv: {message}", file=sys.stderr)
        sys.exit(2)


def main(argv: Optional[List[str]] = None) -> int:
    parser = _Parser(prog="python -m ghv", description="Fuel-optimal GHAME ascent (the ghv CLI).")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("solve", help="solve a scenario (default: the nominal case)")
    p.add_argument("scenario", nargs="?", help="scenario TOML file")
    p.add_argument("--json", action="store_true", help="print the solution as JSON")
    p.add_argument("--csv", metavar="FILE", help="write the node histories as CSV")
    p.add_argument("--plot", metavar="FILE", help="write the figure set (PNG/SVG/PDF)")
    q = sub.add_parser("simulate", help="simulate a scenario closed (or open) loop")
    q.add_argument("scenario", nargs="?", help="scenario TOML file")
    q.add_argument("--json", action="store_true", help="print the result as JSON")
    q.add_argument("--csv", metavar="FILE", help="write the telemetry histories as CSV")
    q.add_argument("--plot", metavar="FILE", help="write the figure set (PNG/SVG/PDF)")
    q.add_argument(
        "--open-loop", action="store_true", help="fly the nominal plan's commands, no re-plans"
    )
    q.add_argument(
        "--tail",
        choices=("time", "speed", "track"),
        default=None,
        help="how the closed loop flies the last plan (default: track)",
    )
    args = parser.parse_args(argv)

    try:
        sc = ghv.Scenario.from_file(args.scenario) if args.scenario else ghv.Scenario.nominal()
    except (ghv.ScenarioError, OSError) as e:
        print(f"ghv: {e}", file=sys.stderr)
        return 2
    try:
        if args.command == "simulate":
            run = ghv.simulate(sc, open_loop=args.open_loop, tail=args.tail)
        else:
            run = ghv.solve(sc)
    except ghv.ScenarioError as e:
        print(f"ghv: {e}", file=sys.stderr)
        return 2
    except (ghv.ConvergenceError, ghv.SimulationError) as e:
        print(f"ghv: {e}", file=sys.stderr)
        return 1
    try:
        if args.csv:
            run.to_csv(args.csv)
        if args.plot:
            ghv.plot([run], args.plot)
    except (OSError, ImportError) as e:
        print(f"ghv: {e}", file=sys.stderr)
        return 1
    if args.json:
        print(run.to_json())
    elif args.command == "simulate":
        print(_sim_summary(sc, run))
    else:
        print(_summary(sc, run))
    return 0


if __name__ == "__main__":
    sys.exit(main())
