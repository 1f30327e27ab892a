"""ghv.campaign: the same records through the Rust thread pool, a process pool and Dask; the
result object (runs, summary, failed, rerun, plot); spec errors."""

import concurrent.futures
import math
import multiprocessing
import os

import pytest

import ghv

# A short ascent (about 54 s from 11,000 to 12,500 ft/s, 40 intervals, re-plans at 0.5 Hz, 0.1 s
# truth steps) with every kind of dispersion drawn at once: 50 runs take about 16 s of CPU. (Such
# a short ascent misses the flight-path tolerance in about a third of these runs: fine here,
# where the records are compared, not the success rate.)
SPEC = """
name = "short campaign"
[initial]
speed_ft_s = 11000
altitude_ft = 120000
[target]
speed_ft_s = 12500
altitude_ft = 130000
[solver]
nodes = 40
[guidance]
wind = "default"
rate_hz = 0.5
freeze_tf_s = 15
open_loop_last_s = 5
[truth]
step_s = 0.1
wind = "default"
[campaign]
runs = 50
seed = 14
threads = 2
[dispersions]
density_factor = { uniform = [0.9, 1.1] }
density_sinusoid_amplitude = { uniform = [0.0, 0.2] }
density_sinusoid_phase_deg = { uniform = [0.0, 360.0] }
thrust_factor = { uniform = [0.9, 1.2] }
cl0_factor = { normal = [1.0, 0.05] }
wind_scale = { uniform = [0.0, 1.5] }
wind_direction_deg = { choice = [-20.0, 0.0, 20.0] }
initial_altitude_error_ft = { uniform = [-300.0, 300.0] }
initial_speed_error_ft_s = { uniform = [-100.0, 100.0] }
initial_heading_error_deg = { uniform = [-0.05, 0.05] }
initial_weight_error_lb = { uniform = [-1000.0, 1000.0] }
attitude_lag_s = { uniform = [0.0, 0.2] }
"""


def timeless(records):
    """The records without max_cycle_ms, the one wall-time field."""
    return [{k: v for k, v in r.items() if k != "max_cycle_ms"} for r in records]


@pytest.fixture(scope="module")
def pooled():
    return ghv.campaign(SPEC, progress=False)


def test_thread_pool_campaign(pooled, tmp_path):
    r = pooled
    assert len(r) == 50 and [x["id"] for x in r.records] == list(range(50))
    keys = {
        "id", "seed", "draws", "targets_met", "final_weight_lb", "altitude_error_ft",
        "speed_error_ft_s", "flight_path_error_deg", "inclination_error_deg", "replans",
        "replan_failures", "max_cycle_iterations", "command_faults", "max_cycle_ms", "reason",
    }
    assert set(r.records[0]) == keys
    assert len(r.records[0]["draws"]) == 12
    # Every draw inside its distribution's support, and the draws differ run to run.
    for x in r.records:
        d = x["draws"]
        assert 0.9 <= d["density_factor"] < 1.1 and 0.9 <= d["thrust_factor"] < 1.2
        assert d["wind_direction_deg"] in (-20.0, 0.0, 20.0)
    assert len({x["seed"] for x in r.records}) == 50
    s = r.summary
    assert s["runs"] == 50 and s["seed"] == 14
    assert s["successes"] == sum(x["targets_met"] for x in r.records)
    assert s["failed_ids"] == [x["id"] for x in r.records if not x["targets_met"]]
    assert s["success_rate"] == s["successes"] / 50
    assert s["command_faults"] == 0 and s["incomplete"] == 0
    # The 90 % Clopper-Pearson lower bound x solves P(Bin(50, x) >= k) = 0.1 (summed here).
    k, x = s["successes"], s["success_lower_90"]
    assert 0 < k < 50
    tail = sum(math.comb(50, j) * x**j * (1 - x) ** (50 - j) for j in range(k, 51))
    assert tail == pytest.approx(0.1, abs=1e-9)
    w = [x["final_weight_lb"] for x in r.records]
    assert s["final_weight_lb"]["mean"] == pytest.approx(sum(w) / len(w), rel=1e-12)
    assert min(w) <= s["final_weight_lb"]["p01"] <= s["final_weight_lb"]["p99"] <= max(w)
    # A rerun is the same run.
    again = r.rerun(17)
    assert timeless([again]) == timeless([r.records[17]])
    # runs / failed: a DataFrame with pandas, else lists.
    try:
        import pandas  # noqa: F401

        assert list(r.runs["id"]) == list(range(50))
        assert "draws.thrust_factor" in r.runs.columns
        assert len(r.failed) == 50 - s["successes"]
        assert list(r.failed["id"]) == s["failed_ids"]
    except ImportError:
        assert r.runs == r.records
    png = tmp_path / "campaign.png"
    r.plot(png)
    assert png.stat().st_size > 10_000
    assert repr(r).startswith("<ghv.CampaignResult 50 runs, seed 14")


def test_process_pool_gives_identical_records(pooled):
    ctx = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(2, mp_context=ctx) as ex:
        r = ghv.campaign(SPEC, executor=ex, progress=False)
    assert timeless(r.records) == timeless(pooled.records)
    drop = lambda s: {k: v for k, v in s.items() if k != "max_cycle_ms"}  # noqa: E731
    assert drop(r.summary) == drop(pooled.summary)


def test_dask_cluster_gives_identical_records(pooled):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster, distributed.Client(cluster) as client:
        r = ghv.campaign(SPEC, executor=client.get_executor(), progress=False)
    assert timeless(r.records) == timeless(pooled.records)


def test_runs_and_seed_override_and_spec_errors(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text(SPEC)
    r = ghv.campaign(os.fspath(p), runs=3, seed=15, progress=False)
    assert r.summary["runs"] == 3 and r.summary["seed"] == 15
    other = ghv.campaign(SPEC, runs=3, progress=False)
    assert [x["seed"] for x in r.records] != [x["seed"] for x in other.records]
    with pytest.raises(ghv.ScenarioError) as e:
        ghv.campaign(SPEC.replace("cl0_factor", "cl0"), progress=False)
    assert e.value.key == "dispersions.cl0"
    with pytest.raises(ValueError):
        ghv.campaign(SPEC, runs=0, progress=False)
