"""Issue 13: the whole cycle on the lockstep graph (plant_sim and smc_controller as processes over
DDS, deterministic): effect hidden in plant_sim -> thesis step and sine -> recording over DDS ->
hydraulic-diagnose --write-params -> atomic load into the running smc_controller -> the same
references again. The other effects run through the cycle's in-process twin
(test_close_the_loop_in_process.py): a DDS cycle costs ~70 s of CPU, the twin ~15 s.

The plant and the controller's model have passive friction (sigma1 300 N s/m, ``--sigma1 300``):
on the thesis' sigma1 1e4 the sine error is a stick-slip limit cycle of ~1 mm that no model
compensation changes (docs/results/diagnosis.md, Closing the loop, where that table is). Effect sizes are those of
the shared recordings (config/effects/*.yaml).
"""
import math

import pytest

import rosutil  # noqa: F401 - isolated ROS_DOMAIN_ID, localhost discovery
from hydraulic_ros.cli.close_loop import START, load_into_controller, run_close_the_loop
from hydraulic_ros.cli.graph_demo import LockstepGraph
from hydraulic_ros.model.parameters import default_config_path, load_parameters, write_parameter_file

# as every DDS test here (docs/developer/history.md, "Test-suite note"): a timing miss on the shared 2 cores is
# re-run once and named by `make test` (-rR); a real regression fails both runs


def test_null_bias_is_named_loaded_into_the_running_controller_and_tracking_improves(tmp_path):
    r = run_close_the_loop("valve_null_bias", str(tmp_path), sigma1=300.0, plots=False, log=lambda m: None)
    assert r.verdict["effect"] == "valve_null_bias", r.verdict["statement"]
    assert r.loaded_params["valve_null_bias"]["new"] == pytest.approx(0.12, rel=0.1)
    assert r.refused is None and r.kept
    # the recording came over DDS complete (the recorder interpolates at most 10 lost samples in a row)
    assert (tmp_path / "identification_run.csv").is_file()
    # sine tracking RMS at least 77 % lower, the bound of the in-process twin (its five noise seeds:
    # 79.8-83.3 %; this lockstep graph: 0.072 -> 0.014 mm, -80.2 % on 20 of 20 cycles, docs/results/
    # graph.md), and the step's steady-state error with it (0.077 -> 0.007 mm)
    assert r.improvement() >= 0.77, (r.before["sine"], r.after["sine"])
    assert r.after["step"]["steady_state_error_m"] < 0.5 * r.before["step"]["steady_state_error_m"]


def test_invalid_written_file_is_refused_and_the_old_model_kept(tmp_path):
    """A diagnosis file whose combination fails validation (rod wider than the bore) is refused as a
    whole by the running controller; its model stays, and a valid file is then taken. Also: an
    effect file given to the whole graph reaches plant_sim only."""
    values = load_parameters().to_dict()
    bad = tmp_path / "bad.yaml"
    write_parameter_file(str(bad), {**values, "valve_null_bias": 0.12, "rod_diameter": 0.05})
    good = tmp_path / "good.yaml"
    write_parameter_file(str(good), {**values, "valve_null_bias": 0.12})
    effect_file = default_config_path("effects/valve_null_bias.yaml")
    with LockstepGraph(str(tmp_path), plant_params={"initial_position": START}, params_file=effect_file,
                       with_estimator=False) as g:
        # the effect file went to every node; only plant_sim takes it (/**/plant_sim): hidden from the rest
        assert g.get_param("plant_sim", "valve_null_bias") == 0.12
        assert g.get_param("smc_controller", "valve_null_bias") == 0.0
        loaded, _, refused = load_into_controller(g, str(bad))
        assert loaded == {} and refused and "rod_diameter" in refused
        assert g.get_param("smc_controller", "valve_null_bias") == 0.0
        assert math.isclose(g.get_param("smc_controller", "rod_diameter"), values["rod_diameter"])
        loaded, _, refused = load_into_controller(g, str(good))
        assert refused is None and loaded["valve_null_bias"]["new"] == 0.12
        assert g.get_param("smc_controller", "valve_null_bias") == 0.12
