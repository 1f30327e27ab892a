"""ghv.simulate and ghv.SimResult: the closed loop against the plan and the CLI, a dispersion that
the open loop misses, determinism, errors, the overlay plot and ``python -m ghv simulate``."""

import json
import math
import os
import shutil
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import ghv
from ghv.plot import PANELS, THROTTLE_PANEL

# Guidance and truth both with the shipped wind profiles: the setting of Table 7.6.
WINDY = dict(guidance_wind="default", truth_wind="default")

HISTORY_NAMES = [
    "time_s",
    "altitude_ft",
    "relative_speed_ft_s",
    "inertial_speed_ft_s",
    "flight_path_deg",
    "heading_deg",
    "alpha_deg",
    "roll_deg",
    "qbar_psf",
    "mach",
    "weight_lb",
    "thrust_lbf",
    "throttle",
    "eta",
]

SUMMARY = [
    "name",
    "mode",
    "tail",
    "targets_met",
    "final_time_s",
    "final_weight_lb",
    "final_altitude_ft",
    "final_inertial_speed_ft_s",
    "final_inclination_deg",
    "final_flight_path_deg",
    "altitude_error_ft",
    "speed_error_ft_s",
    "inclination_error_deg",
    "flight_path_error_deg",
    "max_alpha_deg",
    "min_alpha_deg",
    "max_qbar_psf",
    "qbar_overshoot_psf",
    "min_throttle",
    "min_eta",
    "replans",
    "replan_failures",
    "replan_ms_median",
    "replan_ms_p99",
    "replan_ms_max",
    "replan_cpu_ms_median",
    "replan_cpu_ms_p99",
    "replan_cpu_ms_max",
    "replan_iterations_median",
    "plan_final_time_s",
    "plan_final_weight_lb",
    "command_faults",
    "steps",
]

# Wall-clock and CPU-time fields: the only ones that differ between two identical runs.
WALL = {k for k in SUMMARY if k.startswith(("replan_ms_", "replan_cpu_ms_"))}


def without_wall(d):
    """A SimResult dict without its wall and CPU times (top level and per cycle)."""
    out = {k: v for k, v in d.items() if k not in WALL}
    out["cycles"] = [
        {k: v for k, v in c.items() if k not in ("wall_ms", "cpu_ms")} for c in d["cycles"]
    ]
    return out


def interp_at(t_new, t, y):
    return np.interp(t_new, t, y)


def legend_of(fig):
    """The legend texts of a ghv.plot figure."""
    return [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]


@pytest.fixture(scope="module")
def table_7_6():
    """The nominal case closed loop with guidance and truth winds (Table 7.6; ~2 s)."""
    return ghv.simulate(ghv.Scenario(name="table 7.6", **WINDY))


@pytest.fixture(scope="module")
def density_090():
    """Truth density 10 % low (Table 7.8's first case): closed and open loop (~8 s)."""
    sc = ghv.Scenario(name="density x0.90", truth_density_factor=0.9, **WINDY)
    return ghv.simulate(sc), ghv.simulate(sc, open_loop=True)


def test_table_7_6_closed_loop_meets_the_targets(table_7_6, nominal):
    r = table_7_6
    sc = r.scenario
    d = sc.to_dict()
    tgt, tol = d["target"], d["tolerance"]
    print(f"\n{r!r}")
    assert r.name == "table 7.6" and r.mode == "closed_loop" and r.tail == "track"
    assert r.targets_met
    assert r.replan_failures == 0 and r.replans > 100
    # Table 7.6: the closed-loop final weight is within 0.3 % of the plan's, both of the nominal
    # plan the run started from (planned with the guidance winds) and of ghv.solve's (no wind).
    assert r.final_weight_lb == pytest.approx(r.plan_final_weight_lb, rel=0.003)
    assert r.final_weight_lb == pytest.approx(nominal.final_weight_lb, rel=0.003)
    assert r.final_time_s == pytest.approx(r.plan_final_time_s, abs=5.0)
    # The nominal plan is exposed as a Solution with the same figures.
    p = r.plan
    assert isinstance(p, ghv.Solution) and p.scenario == sc
    assert p.final_weight_lb == pytest.approx(r.plan_final_weight_lb, rel=1e-9)
    assert p.final_time_s == pytest.approx(r.plan_final_time_s, rel=1e-9)
    # Terminal errors: final value minus target, inside the [tolerance] box.
    for key, final, err in [
        ("altitude_ft", r.final_altitude_ft, r.altitude_error_ft),
        ("speed_ft_s", r.final_inertial_speed_ft_s, r.speed_error_ft_s),
        ("inclination_deg", r.final_inclination_deg, r.inclination_error_deg),
        ("flight_path_deg", r.final_flight_path_deg, r.flight_path_error_deg),
    ]:
        assert err == pytest.approx(final - tgt[key], abs=1e-9), key
        assert abs(err) <= tol[key], key
    # The engine cuts off at the target speed.
    assert r.final_inertial_speed_ft_s == pytest.approx(tgt["speed_ft_s"], abs=1e-6)
    assert r.qbar_overshoot_psf is None  # no q-bar limit in this scenario
    assert r.min_throttle == 2.0 and r.min_eta == 1.0  # so full throttle throughout


def test_histories_and_cycles(table_7_6):
    r = table_7_6
    h = r.histories
    assert list(h) == sorted(HISTORY_NAMES)
    n = len(h["time_s"])
    for k, v in h.items():
        assert isinstance(v, np.ndarray) and v.dtype == np.float64 and v.shape == (n,), k
    t = h["time_s"]
    # Every 0.5 s, and the final point.
    assert n == math.floor(r.final_time_s / 0.5 + 1e-9) + 2
    assert t[0] == 0.0 and t[-1] == r.final_time_s
    assert np.all(np.diff(t) > 0)
    np.testing.assert_allclose(np.diff(t[:-1]), 0.5, atol=1e-9)
    i = r.scenario.to_dict()["initial"]
    assert h["altitude_ft"][0] == pytest.approx(i["altitude_ft"], abs=1e-6)
    assert h["inertial_speed_ft_s"][0] == pytest.approx(i["speed_ft_s"], abs=1e-6)
    assert h["weight_lb"][0] == pytest.approx(i["weight_lb"], abs=1e-6)
    assert h["altitude_ft"][-1] == pytest.approx(r.final_altitude_ft, abs=1e-3)
    assert h["inertial_speed_ft_s"][-1] == pytest.approx(r.final_inertial_speed_ft_s, abs=1e-6)
    assert h["weight_lb"][-1] == pytest.approx(r.final_weight_lb, abs=1e-6)
    assert np.all(np.diff(h["weight_lb"]) < 0)  # fuel burns at full throttle
    # The summary's extremes are over every RK4 step, so they bound the 0.5 s histories.
    assert h["alpha_deg"].max() <= r.max_alpha_deg + 1e-12
    assert h["alpha_deg"].min() >= r.min_alpha_deg - 1e-12
    assert h["qbar_psf"].max() <= r.max_qbar_psf + 1e-9
    # The flown trajectory stays near the nominal plan (same speed-time, altitude and weight
    # within 1,000 ft and 1,000 lb at the plan's node times).
    ph = r.plan.histories
    keep = ph["time_s"] <= r.final_time_s
    pt = ph["time_s"][keep]
    dh = np.abs(interp_at(pt, t, h["altitude_ft"]) - ph["altitude_ft"][keep]).max()
    dw = np.abs(interp_at(pt, t, h["weight_lb"]) - ph["weight_lb"][keep]).max()
    print(f"\ntable 7.6: largest difference to the plan: altitude {dh:.0f} ft, weight {dw:.0f} lb")
    assert dh < 1_000.0 and dw < 1_000.0
    # One re-plan record per 1 Hz cycle until the last 20 s of the plan.
    cycles = r.cycles
    assert isinstance(cycles, list) and len(cycles) == r.replans
    ct = np.array([c["time_s"] for c in cycles])
    np.testing.assert_allclose(ct, np.arange(len(cycles)) * 1.0, atol=1e-9)
    assert all(c["status"] == "converged" and c["iterations"] >= 1 for c in cycles)
    assert max(c["wall_ms"] for c in cycles) == r.replan_ms_max
    assert r.replan_ms_median <= r.replan_ms_p99 <= r.replan_ms_max
    assert cycles[-1]["time_to_go_s"] > 19.0  # no re-plan in the last open_loop_last_s = 20 s
    assert cycles[0]["predicted_weight_lb"] == pytest.approx(r.plan_final_weight_lb, rel=1e-9)


def test_matches_the_cli(table_7_6, repo, tmp_path):
    """`ghv simulate --json` (the Rust CLI, release build) and ghv.simulate agree to 1e-9."""
    cargo = os.environ.get("CARGO") or shutil.which("cargo")
    if cargo is None:
        pytest.skip("cargo not found: cannot run the ghv CLI")
    path = tmp_path / "table_7_6.toml"
    path.write_text(table_7_6.scenario.to_toml())
    out = subprocess.run(
        [cargo, "run", "--locked", "--release", "--quiet", "--", "simulate", str(path), "--json"],
        cwd=repo,
        capture_output=True,
        text=True,
        timeout=1800,
        check=True,
    )
    cli = json.loads(out.stdout)
    py = table_7_6.to_dict()
    assert set(py) == set(cli) == set(SUMMARY) | {"histories", "cycles"}
    for k in SUMMARY:
        assert getattr(table_7_6, k) == py[k], k
        if k in WALL:
            continue
        want, got = cli[k], py[k]
        if isinstance(want, float):
            assert math.isclose(got, want, rel_tol=1e-9, abs_tol=1e-9), (k, got, want)
        else:
            assert got == want, k
    assert set(cli["histories"]) == set(table_7_6.histories)
    for k, want in cli["histories"].items():
        np.testing.assert_allclose(table_7_6.histories[k], want, rtol=1e-9, atol=1e-9, err_msg=k)
    assert len(cli["cycles"]) == len(py["cycles"])
    for c_cli, c_py in zip(without_wall(cli)["cycles"], without_wall(py)["cycles"]):
        assert c_cli.keys() == c_py.keys()
        for k, v in c_cli.items():
            if isinstance(v, float):
                assert math.isclose(c_py[k], v, rel_tol=1e-9, abs_tol=1e-9), (k, c_py[k], v)
            else:
                assert c_py[k] == v, k


def test_deterministic_and_releases_the_gil(table_7_6):
    """A second run (on another thread, while this one keeps ticking) gives identical results."""
    result = {}

    def run():
        result["r"] = ghv.simulate(table_7_6.scenario)

    th = threading.Thread(target=run)
    ticks = 0
    t0 = time.perf_counter()
    th.start()
    while th.is_alive():
        ticks += 1
        time.sleep(0.005)
    elapsed = time.perf_counter() - t0
    again = result["r"]
    assert ticks > 0.2 * elapsed / 0.005, (ticks, elapsed)
    assert set(again.histories) == set(table_7_6.histories)
    for k, v in table_7_6.histories.items():
        assert np.array_equal(again.histories[k], v), k
    assert without_wall(again.to_dict()) == without_wall(table_7_6.to_dict())
    assert json.loads(again.to_json()) == again.to_dict()
    r = repr(again)
    assert r.startswith("<ghv.SimResult") and "table 7.6" in r and "targets met" in r


def test_density_dispersion_closed_loop_meets_open_loop_misses(density_090):
    """Truth density x0.90 (Table 7.8): the nominal commands flown open loop end far above the
    target altitude; the closed loop re-plans onto it."""
    cl, ol = density_090
    print(f"\n{cl!r}\n{ol!r}")
    tol = cl.scenario.to_dict()["tolerance"]
    assert cl.mode == "closed_loop" and ol.mode == "open_loop"
    assert cl.targets_met
    assert abs(cl.altitude_error_ft) <= tol["altitude_ft"]
    assert not ol.targets_met
    assert abs(ol.altitude_error_ft) > 5 * tol["altitude_ft"]
    assert ol.replans == 0 and ol.cycles == [] and ol.replan_ms_max == 0.0
    # One nominal plan for both (the dispersion is in the truth only), both cut off at 14,000 ft/s.
    assert cl.plan_final_weight_lb == ol.plan_final_weight_lb
    assert cl.plan_final_time_s == ol.plan_final_time_s
    for r in (cl, ol):
        assert r.final_inertial_speed_ft_s == pytest.approx(14_000.0, abs=1e-6)
    # Thinner air: less thrust (proportional to density), so the closed loop flies longer.
    assert cl.final_time_s > cl.plan_final_time_s


def test_plot_overlays_closed_and_open_loop(density_090, tmp_path):
    pytest.importorskip("matplotlib")
    cl, ol = density_090
    png = tmp_path / "dispersion.png"
    fig = ghv.plot([cl, ol], png)
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    panels = [ax for ax in fig.axes if ax.axison]
    assert [ax.get_ylabel() for ax in panels] == [p[2] for p in PANELS + (THROTTLE_PANEL,)]
    for ax in panels:
        lines = ax.get_lines()
        assert len(lines) == 2, ax.get_ylabel()
        assert [ln.get_linestyle() for ln in lines] == ["-", "--"]
    legend = legend_of(fig)
    assert legend == ["density x0.90 (closed loop)", "density x0.90 (open loop)"]
    # The altitude panel holds the runs' altitude histories (in 1000 ft).
    y = panels[0].get_lines()[1].get_ydata()
    np.testing.assert_allclose(y, ol.histories["altitude_ft"] * 1e-3)
    # Mixed with a Solution (the nominal plan): it has no throttle history.
    fig = ghv.plot([cl.plan, cl, ol], tmp_path / "mixed.svg")
    panels = [ax for ax in fig.axes if ax.axison]
    assert [len(ax.get_lines()) for ax in panels] == [3, 3, 3, 3, 3, 2]
    legend = legend_of(fig)
    assert legend[0] == "density x0.90 (plan)"


def test_bad_input_raises():
    with pytest.raises(ghv.ScenarioError) as e:
        ghv.Scenario(truth_density=0.9, **WINDY)
    assert e.value.key == "truth.density"
    with pytest.raises(ghv.ScenarioError) as e:
        ghv.simulate("[truth]\ndensity_factor = 20.0\n")
    assert e.value.key == "truth.density_factor" and "20" in str(e.value)
    with pytest.raises(ghv.ScenarioError) as e:
        ghv.simulate(ghv.Scenario(guidance_wind="/nonexistent/wind.csv"))
    assert e.value.key == "guidance.wind"
    with pytest.raises(ValueError) as e:
        ghv.simulate(None, tail="sideways")
    assert not isinstance(e.value, ghv.ScenarioError) and "sideways" in str(e.value)
    assert issubclass(ghv.SimulationError, RuntimeError)


def test_python_m_ghv_simulate(tmp_path):
    sc = ghv.Scenario(name="cli", **WINDY)
    path = tmp_path / "cli.toml"
    path.write_text(sc.to_toml())
    csv = tmp_path / "h.csv"
    cmd = [sys.executable, "-m", "ghv", "simulate", str(path)]
    r = subprocess.run(
        cmd + ["--json", "--open-loop", "--csv", str(csv)], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    want = ghv.simulate(sc, open_loop=True)
    assert json.loads(r.stdout) == want.to_dict()  # open loop: no wall times
    header = csv.read_text().splitlines()[0].split(",")
    assert header == HISTORY_NAMES
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    for j, k in enumerate(header):
        np.testing.assert_array_equal(data[:, j], want.histories[k], err_msg=k)
    r = subprocess.run(cmd + ["--open-loop", "--tail", "speed"], capture_output=True, text=True)
    assert r.returncode == 0 and "ghv simulate (open_loop): cli" in r.stdout
    assert "targets met" in r.stdout and "final weight (lb)" in r.stdout
    r = subprocess.run(cmd + ["--tail", "sideways"], capture_output=True, text=True)
    assert r.returncode == 2
    bad = tmp_path / "no-such-dir" / "h.csv"
    r = subprocess.run(cmd + ["--open-loop", "--csv", str(bad)], capture_output=True, text=True)
    assert r.returncode == 1 and str(bad) in r.stderr, r.stderr
    path.write_text("[truth]\ndensity = 0.9\n")
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 2 and "truth.density" in r.stderr


def test_to_csv_and_an_unwritable_path(table_7_6, tmp_path):
    """SimResult.to_csv writes ghv simulate's CSV; a path in a missing directory raises an
    OSError naming the path (and leaves nothing behind)."""
    p = tmp_path / "sim.csv"
    table_7_6.to_csv(p)
    lines = p.read_text().splitlines()
    assert lines[0].split(",") == HISTORY_NAMES
    data = np.loadtxt(p, delimiter=",", skiprows=1)
    assert data.shape == (len(table_7_6.histories["time_s"]), len(HISTORY_NAMES))
    for j, k in enumerate(HISTORY_NAMES):
        np.testing.assert_array_equal(data[:, j], table_7_6.histories[k], err_msg=k)
    bad = tmp_path / "no-such-dir" / "sim.csv"
    with pytest.raises(OSError) as e:
        table_7_6.to_csv(bad)
    assert str(bad) in str(e.value)
    assert not bad.parent.exists()
