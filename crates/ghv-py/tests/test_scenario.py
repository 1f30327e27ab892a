"""ghv.Scenario: TOML text and files, keyword arguments, round trips, and the errors naming the key."""

from pathlib import Path

import pytest

import ghv


def test_nominal_defaults():
    sc = ghv.Scenario()
    d = sc.to_dict()
    assert sc.name == "nominal"
    assert sc == ghv.Scenario.nominal()
    assert d["initial"]["altitude_ft"] == 85_000.0
    assert d["initial"]["speed_ft_s"] == 5_500.0
    assert d["initial"]["weight_lb"] == 280_000.0
    assert d["target"] == {
        "altitude_ft": 130_000.0,
        "speed_ft_s": 14_000.0,
        "inclination_deg": 51.6,
        "flight_path_deg": 0.0,
    }
    assert d["earth"]["rotating"] is True


def test_keyword_forms_agree():
    flat = ghv.Scenario(initial_altitude_ft=70_000, constraints_alpha_max_deg=8.5, solver_nodes=60)
    nested = ghv.Scenario(
        initial={"altitude_ft": 70_000.0}, constraints={"alpha_max_deg": 8.5}, solver={"nodes": 60}
    )
    text = ghv.Scenario(
        "[initial]\naltitude_ft = 70000.0\n[constraints]\nalpha_max_deg = 8.5\n[solver]\nnodes = 60\n"
    )
    assert flat == nested == text
    assert flat.to_dict()["constraints"]["alpha_max_deg"] == 8.5
    assert flat.to_dict()["solver"]["nodes"] == 60


def test_file_string_and_pathlike(tmp_path: Path):
    p = tmp_path / "case.toml"
    p.write_text('name = "case"\n[initial]\naltitude_ft = 75000.0\n[earth]\nrotating = false\n')
    for sc in (ghv.Scenario(p), ghv.Scenario(str(p)), ghv.Scenario.from_file(p)):
        assert sc.name == "case"
        assert sc.to_dict()["initial"]["altitude_ft"] == 75_000.0
        assert sc.to_dict()["earth"]["rotating"] is False
    # Keyword arguments override the file.
    over = ghv.Scenario(p, initial_altitude_ft=80_000.0, name="over")
    assert over.name == "over" and over.to_dict()["initial"]["altitude_ft"] == 80_000.0
    with pytest.raises(OSError):
        ghv.Scenario(tmp_path / "missing.toml")
    with pytest.raises(OSError):
        ghv.Scenario("missing.toml")


def test_toml_round_trip_and_replace():
    sc = ghv.Scenario(name="rt", initial_heading_deg=40.0, constraints_alpha_max_deg=8.5)
    assert ghv.Scenario.from_toml(sc.to_toml()) == sc
    assert ghv.Scenario(sc.to_toml()) == sc
    r = sc.replace(initial_altitude_ft=60_000.0)
    assert r.to_dict()["initial"]["altitude_ft"] == 60_000.0
    assert r.to_dict()["initial"]["heading_deg"] == 40.0
    assert sc.to_dict()["initial"]["altitude_ft"] == 85_000.0  # unchanged
    assert "85000 ft" in repr(sc) and "rt" in repr(sc)


def test_simulation_tables():
    """[guidance], [truth] and [tolerance] (read by ghv.simulate): defaults and the keyword forms."""
    d = ghv.Scenario().to_dict()
    # The defaults of the dissertation's guidance runs (Sec. 7.2): 1 Hz re-plans, no re-plan in the
    # last 20 s, no wind, nominal truth models, RK4 at 0.02 s; the final time is never held (ghv's
    # default, where Sec. 7.2 holds it in the last 50 s) and the plans use smoothed models.
    defaults = {
        "guidance": {
            "rate_hz": 1.0,
            "freeze_tf_s": 0.0,
            "open_loop_last_s": 20.0,
            "wind": "none",
            "qbar_lookahead_s": 5.0,
            "throttle_min": 0.1,
            "real_time_iterations": True,
            "reuse_factorization": True,
            "smooth_models": True,
        },
        "truth": {
            "density_factor": 1.0,
            "density_sinusoid": False,
            "thrust_factor": 1.0,
            "cl0_factor": 1.0,
            "wind": "none",
            "step_s": 0.02,
            "attitude_lag_s": 0.0,
        },
        "tolerance": {
            "altitude_ft": 500.0,
            "speed_ft_s": 20.0,
            "flight_path_deg": 0.2,
            "inclination_deg": 0.05,
        },
    }
    for table, keys in defaults.items():
        for k, v in keys.items():
            assert d[table][k] == v, f"{table}.{k}"
    assert "qbar_max_psf" not in d["guidance"]  # no q-bar limit unless given
    flat = ghv.Scenario(
        guidance_wind="default",
        guidance_qbar_max_psf=1000,
        truth_density_factor=0.9,
        truth_density_sinusoid=True,
        tolerance_altitude_ft=250.0,
    )
    nested = ghv.Scenario(
        guidance={"wind": "default", "qbar_max_psf": 1000.0},
        truth={"density_factor": 0.9, "density_sinusoid": True},
        tolerance={"altitude_ft": 250},
    )
    text = ghv.Scenario(
        '[guidance]\nwind = "default"\nqbar_max_psf = 1000.0\n'
        "[truth]\ndensity_factor = 0.9\ndensity_sinusoid = true\n"
        "[tolerance]\naltitude_ft = 250.0\n"
    )
    assert flat == nested == text
    assert ghv.Scenario.from_toml(flat.to_toml()) == flat
    d = flat.to_dict()
    assert d["guidance"]["qbar_max_psf"] == 1000.0 and d["truth"]["density_factor"] == 0.9
    assert flat.replace(truth_density_factor=1.0).to_dict()["truth"]["density_sinusoid"] is True


@pytest.mark.parametrize(
    "kwargs, key",
    [
        (dict(initial_altitude=3.0), "initial.altitude"),  # unknown key in a table
        (dict(bogus=1), "bogus"),  # unknown keyword argument
        (dict(initial={"weight": 1.0}), "initial.weight"),
        (dict(initial_altitude_ft=-5.0), "initial.altitude_ft"),  # out of range
        (dict(initial_weight_lb=float("nan")), "initial.weight_lb"),  # not finite
        (dict(initial_altitude_ft="high"), "initial.altitude_ft"),  # wrong type
        (dict(target_speed_ft_s=5_000.0), "target.speed_ft_s"),  # slower than the start
        (dict(target_inclination_deg=20.0), "target.inclination_deg"),  # below the latitude
        (dict(constraints_alpha_max_deg=30.0), "constraints.alpha_max_deg"),
        (dict(solver_nodes=5), "solver.nodes"),
        (dict(initial_velocity_frame="sideways"), "initial.velocity_frame"),
        (dict(truth_density=0.9), "truth.density"),  # the simulation tables too
        (dict(truth_density_factor=20.0), "truth.density_factor"),
        (dict(guidance={"rate": 2.0}), "guidance.rate"),
        (dict(guidance_rate_hz=0.0), "guidance.rate_hz"),
        (dict(guidance_throttle_min=1.5), "guidance.throttle_min"),
        (dict(tolerance_altitude_ft=-1.0), "tolerance.altitude_ft"),
        (dict(truth_density_sinusoid=2.0), "truth.density_sinusoid"),  # wrong type
    ],
)
def test_bad_keywords_name_the_key(kwargs, key):
    with pytest.raises(ghv.ScenarioError) as info:
        ghv.Scenario(**kwargs)
    assert info.value.key == key
    assert key in str(info.value)
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize(
    "text, key",
    [
        ("[initial]\naltitude = 85000.0\n", "initial.altitude"),
        ("[bogus]\nx = 1\n", "bogus"),
        ("[initial]\nweight_lb = -5.0\n", "initial.weight_lb"),
        ("[target]\naltitude_ft = 1e9\n", "target.altitude_ft"),
        ("[solver]\nnodes = 1000\n", "solver.nodes"),
    ],
)
def test_bad_toml_names_the_key(text, key):
    with pytest.raises(ghv.ScenarioError) as info:
        ghv.Scenario.from_toml(text)
    assert info.value.key == key
    assert key in str(info.value)


def test_huge_and_tiny_values_print_short():
    """An out-of-range 1e308 is shown as 1e308, not as its 309 digits."""
    with pytest.raises(ghv.ScenarioError) as info:
        ghv.Scenario(initial_speed_ft_s=1e308)
    assert info.value.key == "initial.speed_ft_s"
    assert "1e308 is outside [1000, 26000]" in str(info.value), str(info.value)
    with pytest.raises(ghv.ScenarioError) as info:
        ghv.Scenario.from_toml("[truth]\nstep_s = 1e-300\n")
    assert "1e-300 is outside [0.0001, 1]" in str(info.value), str(info.value)


def test_toml_syntax_error():
    with pytest.raises(ghv.ScenarioError) as info:
        ghv.Scenario.from_toml("[initial\naltitude_ft = 1\n")
    assert info.value.key == ""


def test_solve_rejects_bad_arguments_before_solving():
    with pytest.raises(ghv.ScenarioError) as info:
        ghv.solve(ghv.Scenario(), nodes=5)
    assert info.value.key == "solver.nodes"
    with pytest.raises(ghv.ScenarioError) as info:
        ghv.solve_many([ghv.Scenario(), "[initial]\naltitude = 1.0\n"])
    assert info.value.key == "initial.altitude"
    with pytest.raises(ValueError):
        ghv.solve_many([ghv.Scenario()], threads=0)
    with pytest.raises(TypeError):
        ghv.solve(ghv.Scenario(), bogus=1)
    assert ghv.solve_many([]) == []
