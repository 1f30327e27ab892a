"""ghv.solve and ghv.Solution: the CLI's answer, the histories, warm starts, failures, solve_many."""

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

SUMMARY = [
    "name",
    "converged",
    "status",
    "final_time_s",
    "final_weight_lb",
    "final_altitude_ft",
    "final_inertial_speed_ft_s",
    "final_inclination_deg",
    "final_flight_path_deg",
    "max_alpha_deg",
    "min_alpha_deg",
    "max_qbar_psf",
    "max_bank_deg",
    "newton_iterations",
    "continuation_steps",
    "corrected",
    "mix_eps",
    "corner_smoothing_m",
    "start",
    "solve_time_ms",
    "intervals",
    "max_abs_dh_dalpha",
]

SENSITIVITIES = [
    "initial_altitude_lb_per_ft",
    "initial_speed_lb_per_ft_s",
    "initial_flight_path_lb_per_deg",
    "initial_weight_lb_per_lb",
    "target_altitude_lb_per_ft",
    "target_speed_lb_per_ft_s",
    "target_inclination_lb_per_deg",
    "target_flight_path_lb_per_deg",
    "density_factor_lb",
    "thrust_factor_lb",
    "cl0_factor_lb",
]


def close(a, b, tol=1e-9):
    return math.isclose(a, b, rel_tol=tol, abs_tol=tol)


def test_nominal_matches_the_cli(nominal, repo):
    """`ghv solve --json` (the Rust CLI, release build) and ghv.solve agree to 1e-9."""
    cargo = os.environ.get("CARGO") or shutil.which("cargo")
    if cargo is None:
        pytest.skip("cargo not found: cannot run the ghv CLI")
    out = subprocess.run(
        [cargo, "run", "--locked", "--release", "--quiet", "--", "solve", "--json"],
        cwd=repo,
        capture_output=True,
        text=True,
        timeout=1800,
        check=True,
    )
    cli = json.loads(out.stdout)
    py = nominal.to_dict()
    assert set(py) == set(cli) == set(SUMMARY) | {"histories", "sensitivities"}
    assert set(nominal.sensitivities) == set(cli["sensitivities"]) == set(SENSITIVITIES)
    for k, want in cli["sensitivities"].items():
        got = nominal.sensitivities[k]
        assert py["sensitivities"][k] == got, k
        assert close(got, want), f"{k}: python {got!r}, cli {want!r}"
    for k in SUMMARY:
        if k == "solve_time_ms":
            continue
        want, got = cli[k], py[k]
        assert getattr(nominal, k) == got, k
        if isinstance(want, float):
            assert close(got, want), f"{k}: python {got!r}, cli {want!r}, diff {got - want:.3e}"
        else:
            assert got == want, k
    assert set(nominal.histories) == set(cli["histories"])
    for k, want in cli["histories"].items():
        got = nominal.histories[k]
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9, err_msg=k)


def test_histories(nominal):
    h = nominal.histories
    m = nominal.intervals
    assert m == 100
    for k, v in h.items():
        assert isinstance(v, np.ndarray) and v.dtype == np.float64 and v.shape == (m + 1,), k
    # The first node is the initial state (the nominal scenario).
    i = ghv.Scenario.nominal().to_dict()["initial"]
    assert h["time_s"][0] == 0.0
    assert h["altitude_ft"][0] == pytest.approx(i["altitude_ft"], abs=1e-6)
    assert h["inertial_speed_ft_s"][0] == pytest.approx(i["speed_ft_s"], abs=1e-6)
    assert h["flight_path_deg"][0] == pytest.approx(i["flight_path_deg"], abs=1e-9)
    assert h["weight_lb"][0] == pytest.approx(i["weight_lb"], abs=1e-6)
    assert h["latitude_deg"][0] == pytest.approx(i["latitude_deg"], abs=1e-9)
    assert h["longitude_deg"][0] == pytest.approx(i["longitude_deg"], abs=1e-9)
    # Time runs forward and the weight never increases (fuel only burns).
    assert np.all(np.diff(h["time_s"]) > 0)
    assert np.all(np.diff(h["weight_lb"]) <= 0)
    assert h["time_s"][-1] == pytest.approx(nominal.final_time_s, rel=1e-12)
    assert h["weight_lb"][-1] == pytest.approx(nominal.final_weight_lb, rel=1e-12)
    # The last node meets the target within the solver's tolerances (its Newton residual is
    # ~1e-10 nondimensional: well below a foot, a hundredth of a ft/s and 1e-6 deg).
    t = ghv.Scenario.nominal().to_dict()["target"]
    assert h["altitude_ft"][-1] == pytest.approx(t["altitude_ft"], abs=0.1)
    assert nominal.final_altitude_ft == pytest.approx(t["altitude_ft"], abs=0.1)
    assert h["inertial_speed_ft_s"][-1] == pytest.approx(t["speed_ft_s"], abs=0.01)
    assert nominal.final_inertial_speed_ft_s == pytest.approx(t["speed_ft_s"], abs=0.01)
    assert h["flight_path_deg"][-1] == pytest.approx(t["flight_path_deg"], abs=1e-6)
    assert nominal.final_inclination_deg == pytest.approx(t["inclination_deg"], abs=1e-6)
    # Alpha stays inside the model's bounds; the summary is the histories' extremes.
    assert nominal.max_alpha_deg == h["alpha_deg"].max() <= 21.0
    assert nominal.min_alpha_deg == h["alpha_deg"].min() >= -3.0
    assert nominal.max_qbar_psf == h["qbar_psf"].max()


def test_solution_outputs(nominal, tmp_path):
    assert nominal.converged and nominal.status == "Converged"
    assert nominal.scenario == ghv.Scenario.nominal()
    r = repr(nominal)
    assert r.startswith("<ghv.Solution") and "nominal" in r and "lb" in r
    d = nominal.to_dict()
    assert json.loads(json.dumps(d)) == d
    assert json.loads(nominal.to_json()) == d
    p = tmp_path / "nominal.csv"
    nominal.to_csv(p)
    header = p.read_text().splitlines()[0].split(",")
    assert header[0] == "time_s" and set(header) == set(nominal.histories)
    data = np.loadtxt(p, delimiter=",", skiprows=1)
    assert data.shape == (nominal.intervals + 1, len(header))
    for j, k in enumerate(header):
        np.testing.assert_array_equal(data[:, j], nominal.histories[k])
    # A path in a missing directory: an OSError naming the path.
    bad = tmp_path / "no-such-dir" / "nominal.csv"
    with pytest.raises(OSError) as e:
        nominal.to_csv(bad)
    assert str(bad) in str(e.value)
    assert not bad.parent.exists()


def test_warm_start_from_a_neighbour(nominal):
    sc = ghv.Scenario(name="warm", initial_altitude_ft=86_000.0)
    warm = ghv.solve(sc, warm_start=nominal)
    assert warm.start == "warm" and warm.converged
    assert warm.histories["altitude_ft"][0] == pytest.approx(86_000.0, abs=1e-6)
    assert warm.final_altitude_ft == pytest.approx(130_000.0, abs=0.1)
    # A higher start ends heavier (Table 7.1's trend).
    assert warm.final_weight_lb > nominal.final_weight_lb
    # A coarser grid from the same warm start (resampled).
    coarse = ghv.solve(sc, nodes=50, warm_start=nominal)
    assert coarse.intervals == 50 and coarse.histories["time_s"].shape == (51,)


def test_deferred_correction_reaches_the_fine_grid_optimum(nominal):
    """solver.deferred_correction: the corrected M = 100 nominal weight lies within a twentieth of
    the midpoint solution's error of the Richardson extrapolation of M = 200 and M = 400 midpoint
    solutions (measured 0.001 lb against 0.77 lb), and within 0.1 lb of the method notes' direct
    collocation optimum (234,920.6 lb)."""
    assert not nominal.corrected
    fine = {m: ghv.solve(ghv.Scenario(solver={"nodes": m, "max_nodes": m})) for m in (200, 400)}
    rich = (4.0 * fine[400].final_weight_lb - fine[200].final_weight_lb) / 3.0
    dc = ghv.solve(ghv.Scenario(solver={"deferred_correction": True}))
    assert dc.corrected and dc.intervals == 100
    assert abs(dc.final_weight_lb - rich) < 0.05 * abs(nominal.final_weight_lb - rich)
    assert dc.final_weight_lb == pytest.approx(234_920.6, abs=0.1)
    assert dc.to_dict()["corrected"] is True


def test_controls_at_gives_the_node_controls_at_the_nodes(nominal):
    """Solution.controls_at: the control law equals the node controls at the node times (to the
    control search's precision) and lies between neighbouring node values at a midpoint of the
    smooth climb; the law built by the first call serves the later ones (the same values); a
    non-finite time raises."""
    h = nominal.histories
    alpha, bank = nominal.controls_at(h["time_s"])
    assert alpha.shape == bank.shape == h["time_s"].shape
    again = nominal.controls_at(h["time_s"][::-1])
    np.testing.assert_array_equal(again[0][::-1], alpha)
    np.testing.assert_array_equal(again[1][::-1], bank)
    np.testing.assert_allclose(alpha, h["alpha_deg"], atol=1e-6)
    np.testing.assert_allclose(bank, h["bank_deg"], atol=1e-6)
    k = 50
    mid = 0.5 * (h["time_s"][k] + h["time_s"][k + 1])
    a, _ = nominal.controls_at([mid])
    lo, hi = sorted((h["alpha_deg"][k], h["alpha_deg"][k + 1]))
    assert lo - 1e-3 <= a[0] <= hi + 1e-3
    with pytest.raises((ValueError, ghv.ConvergenceError)):
        nominal.controls_at([float("nan")])


# A target the vehicle cannot reach from the nominal start: 25,000 ft/s (near orbital speed) is
# beyond what the scramjet can give; the solve stalls after ~200 Newton iterations (~8 s).
UNREACHABLE = dict(name="too fast", target_speed_ft_s=25_000.0)


def test_failed_solve_raises_convergence_error_and_releases_the_gil():
    result = {}

    def run():
        try:
            ghv.solve(ghv.Scenario(**UNREACHABLE))
        except Exception as e:  # noqa: BLE001 - handed to the main thread
            result["error"] = e

    t = threading.Thread(target=run)
    ticks = 0
    t0 = time.perf_counter()
    t.start()
    while t.is_alive():
        ticks += 1
        time.sleep(0.005)
    elapsed = time.perf_counter() - t0
    e = result.get("error")
    assert isinstance(e, ghv.ConvergenceError), repr(e)
    assert isinstance(e, RuntimeError)
    assert e.status in (
        "LineSearchStalled",
        "Stalled",
        "MaxIterations",
        "SingularJacobian",
        "NonFinite",
    )
    assert e.status in str(e)
    assert isinstance(e.iterations, int) and e.iterations > 0
    assert isinstance(e.link, str) and e.link
    assert 0.0 <= e.reached < 1.0
    # The main thread kept running while the solver worked (the GIL was released): at least
    # a fifth of the 5 ms ticks the solve's duration allows.
    assert ticks > 0.2 * elapsed / 0.005, (ticks, elapsed)


def test_cold_budget_key_bounds_the_solve():
    """[solver] max_newton_iterations: the nominal case (6 Newton iterations from the stored
    seed) with a budget of 2 raises ConvergenceError after exactly 2, saying the budget is
    spent; 0 is an invalid scenario naming the key."""
    with pytest.raises(ghv.ConvergenceError) as info:
        ghv.solve("[solver]\nmax_newton_iterations = 2\n")
    e = info.value
    assert e.iterations == 2, str(e)
    assert "budget of 2 Newton iterations spent" in str(e)
    with pytest.raises(ValueError, match="solver.max_newton_iterations"):
        ghv.solve("[solver]\nmax_newton_iterations = 0\n")


def test_target_beyond_the_models_is_refused_with_the_reason():
    # 26,000 ft/s at 130,000 ft: Mach at least 24.10 at the target (GHAME's range ends at 24),
    # refused before the solve (it used to fail after ~20 s of continuation).
    t0 = time.perf_counter()
    with pytest.raises(ghv.InfeasibleError) as info:
        ghv.solve(ghv.Scenario(name="beyond Mach 24", target_speed_ft_s=26_000.0))
    print(f"\nrefused in {1e3 * (time.perf_counter() - t0):.1f} ms: {info.value}")
    e = info.value
    assert isinstance(e, ghv.ConvergenceError) and isinstance(e, RuntimeError)
    assert e.status == "Infeasible" and e.iterations == 0 and e.reached == 0.0
    assert e.condition == "target_mach"
    assert e.target_speed_ft_s == pytest.approx(26_000.0)
    assert e.max_speed_ft_s == pytest.approx(25_896.0, abs=1.0)
    assert e.excess_ft_s == pytest.approx(e.target_speed_ft_s - e.max_speed_ft_s)
    assert "infeasible target (target_mach)" in str(e) and "Mach" in str(e)


# Table 7.1 (Murillo 2010; rotating Earth, no wind, to 130,000 ft, 14,000 ft/s, 51.6 deg, 0 deg):
# initial altitude (ft), final weight (lb).
TABLE_7_1 = [
    (55_000.0, 233_138.0),
    (60_000.0, 233_744.0),
    (65_000.0, 234_113.0),
    (70_000.0, 234_344.0),
    (75_000.0, 234_501.0),
    (80_000.0, 234_617.0),
    (85_000.0, 234_711.0),
    (90_000.0, 234_769.0),
    (95_000.0, 234_795.0),
]


@pytest.mark.slow
def test_table_7_1_with_solve_many():
    base = ghv.Scenario()
    cases = [base.replace(name=f"h0 = {h:.0f} ft", initial_altitude_ft=h) for h, _ in TABLE_7_1]
    t0 = time.perf_counter()
    sols = ghv.solve_many(cases, threads=2)
    print(f"\nTable 7.1: 9 cold solves on 2 threads in {time.perf_counter() - t0:.1f} s")
    assert len(sols) == len(cases)
    for (h, w_ref), sc, s in zip(TABLE_7_1, cases, sols):
        assert isinstance(s, ghv.Solution), f"{h} ft: {s!r}"
        assert s.name == sc.name and s.scenario == sc  # results come back in order
        assert s.histories["altitude_ft"][0] == pytest.approx(h, abs=1e-6)
        assert s.final_altitude_ft == pytest.approx(130_000.0, abs=0.1)
        print(f"  {h:8.0f} ft: {s.final_weight_lb:10.1f} lb (text {w_ref:.0f}), {s.final_time_s:.1f} s")
        assert s.final_weight_lb == pytest.approx(w_ref, rel=0.003)
    weights = [s.final_weight_lb for s in sols]
    assert all(b > a for a, b in zip(weights, weights[1:])), weights


@pytest.mark.slow
def test_solve_many_returns_errors_in_place(nominal):
    sols = ghv.solve_many([ghv.Scenario(**UNREACHABLE), ghv.Scenario.nominal()], threads=2)
    assert isinstance(sols[0], ghv.ConvergenceError) and sols[0].status
    assert isinstance(sols[1], ghv.Solution)
    # Another planner on another thread gives the same answer as ghv.solve.
    assert sols[1].final_weight_lb == nominal.final_weight_lb


def test_python_m_ghv(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[initial]\naltitude = 1.0\n")
    r = subprocess.run(
        [sys.executable, "-m", "ghv", "solve", str(bad)], capture_output=True, text=True
    )
    assert r.returncode == 2 and "initial.altitude" in r.stderr
    r = subprocess.run([sys.executable, "-m", "ghv", "frobnicate"], capture_output=True, text=True)
    assert r.returncode == 2
    r = subprocess.run([sys.executable, "-m", "ghv", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "solve" in r.stdout


@pytest.mark.slow
def test_python_m_ghv_solve(tmp_path, nominal):
    sc = tmp_path / "nominal.toml"
    sc.write_text(ghv.Scenario.nominal().to_toml())
    png = tmp_path / "fig.png"
    csv = tmp_path / "h.csv"
    r = subprocess.run(
        [sys.executable, "-m", "ghv", "solve", str(sc), "--json", "--plot", str(png), "--csv", str(csv)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["final_weight_lb"] == nominal.final_weight_lb
    assert png.stat().st_size > 1000 and csv.stat().st_size > 1000
    r = subprocess.run([sys.executable, "-m", "ghv", "solve", str(sc)], capture_output=True, text=True)
    assert r.returncode == 0 and "final weight (lb)" in r.stdout


@pytest.mark.slow
def test_reversal_grid_key_clusters_the_nodes_at_the_roll_reversal():
    """[solver] reversal_grid: the 55,000 ft case of Table 7.1 reverses its roll inside an
    interval of the uniform grid, so by default it is re-solved on a grid clustered there (the
    start says so; here a third of the refinement converges, steps about 0.7 of the others at
    the reversal: measured 1.43x between the largest and smallest), and with the key false it
    keeps the uniform grid (equal steps); the two weights agree within 1 lb."""
    text = "[initial]\naltitude_ft = 55000\n"
    clustered = ghv.solve(text)
    uniform = ghv.solve(text + "[solver]\nreversal_grid = false\n")
    assert "re-solved on a grid clustered" in clustered.start
    assert "re-solved" not in uniform.start
    steps = {k: np.diff(s.histories["time_s"]) for k, s in (("c", clustered), ("u", uniform))}
    assert steps["c"].max() > 1.3 * steps["c"].min()
    np.testing.assert_allclose(steps["u"], steps["u"][0], rtol=1e-9)
    assert abs(clustered.final_weight_lb - uniform.final_weight_lb) < 1.0


@pytest.mark.slow
def test_extremals_55kft_reports_the_families_and_returns_the_best():
    """solve(..., extremals=True) on the 55,000 ft case of Table 7.1: the default (rolled) and
    the upright families with different weights, the best (heaviest) returned, and the weights
    equal to independent solves of each (the scenario alone, and with max_bank_deg = 90)."""
    text = "[initial]\naltitude_ft = 55000\n"
    s = ghv.solve(text, extremals=True)
    fam = {e["family"]: e for e in s.extremals}
    assert {"default", "upright"} <= set(fam), s.extremals
    rolled = ghv.solve(text)
    upright = ghv.solve(text + "[constraints]\nmax_bank_deg = 90\n")
    assert close(fam["default"]["final_weight_lb"], rolled.final_weight_lb)
    assert close(fam["upright"]["final_weight_lb"], upright.final_weight_lb)
    assert upright.final_weight_lb < rolled.final_weight_lb - 500.0
    assert fam["upright"]["max_bank_deg"] <= 90.0 + 1e-9
    # Exactly one marked best, the heaviest (a tie within 1e-6 lb goes to the earlier family).
    marked = [e for e in s.extremals if e["best"]]
    assert len(marked) == 1, s.extremals
    best = marked[0]
    top = max(e["final_weight_lb"] for e in s.extremals if e["converged"] and e["feasible"])
    assert best["final_weight_lb"] >= top - 1e-6
    assert close(s.final_weight_lb, best["final_weight_lb"])
    assert close(s.final_weight_lb, rolled.final_weight_lb)
    assert json.loads(s.to_json())["extremals"] == s.extremals
    assert ghv.solve().extremals is None
    assert "extremals" not in json.loads(ghv.solve().to_json())


@pytest.mark.slow
def test_extremals_180kft_dive_and_climb_first_seeds_reach_the_diving_optimum():
    """solve(..., extremals=True) on 90,000 -> 180,000 ft at 14,000 ft/s: the dive-first and
    climb-first families (seeded 3 deg below / above the initial flight path) both converge
    onto the plain solve's extremal (an independent solve), which dives first (dive_ft)."""
    text = "[initial]\naltitude_ft = 90000\n[target]\naltitude_ft = 180000\nspeed_ft_s = 14000\n"
    s = ghv.solve(text, extremals=True)
    fam = {e["family"]: e for e in s.extremals}
    assert {"default", "dive-first", "climb-first"} <= set(fam), s.extremals
    plain = ghv.solve(text)
    alt = plain.histories["altitude_ft"]
    assert alt[0] - min(alt) > 500.0
    for name in ("default", "dive-first", "climb-first"):
        e = fam[name]
        assert e["converged"], e
        assert abs(e["final_weight_lb"] - plain.final_weight_lb) <= 1e-6, e
        assert abs(e["dive_ft"] - (alt[0] - min(alt))) <= 1.0, e
