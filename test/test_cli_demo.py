"""Command-line tools refuse bad input with one line and a non-zero exit."""
import json
import subprocess
import sys

import pytest
from cli_output import error_lines

from hydraulic_ros.cli import demo


def _run(mod, *args):
    return subprocess.run([sys.executable, "-m", mod, *args], capture_output=True, text=True, timeout=300)


def test_unknown_option_one_line():
    r = _run("hydraulic_ros.cli.demo", "--bogus")
    assert r.returncode == 2
    assert len(error_lines(r.stderr)) == 1 and "--bogus" in r.stderr


@pytest.mark.parametrize("args,fragment", [
    (["--step", "0"], "--step must be > 0"),
    (["--duration", "-1"], "--duration must be > 0"),
    (["--start", "0.15"], "outside the stroke"),
    (["--start", "-0.01"], "outside the stroke"),
])
def test_bad_setpoints_one_line(args, fragment):
    r = _run("hydraulic_ros.cli.demo", *args, "--no-robustness")
    assert r.returncode == 2
    assert len(error_lines(r.stderr)) == 1 and fragment in r.stderr


def test_bad_params_file(tmp_path):
    f = tmp_path / "p.yaml"
    from hydraulic_ros.model.parameters import default_config_path

    f.write_text(open(default_config_path()).read().replace("beta: 1.816e+6", "beta: -5.0"))
    r = _run("hydraulic_ros.cli.demo", "--params", str(f), "--no-robustness")
    assert r.returncode == 2
    assert len(error_lines(r.stderr)) == 1 and "'beta'" in r.stderr


def test_demo_json_and_plots(tmp_path, capsys):
    """The whole demo (with its robustness table): every row carries reachability and the
    friction's released energy; reachable passive rows meet the bound; misses say why."""
    assert demo.main(["--json", "--plots", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["step"]["steady_state_error_m"] < 5e-5
    assert out["chattering"]["ratio"] >= 10
    assert {p.name for p in tmp_path.iterdir()} >= {"step.png", "sine.png"}
    assert out["passivity"]["bound"] == pytest.approx(920 * 89 / 184) and not out["passivity"]["passive"]
    rows = out["robustness"]
    assert len(rows) == 12
    for r in rows:
        assert {"reachable", "reach_time_s", "friction_released_energy", "friction_released_energy_j"} <= set(r)
        assert r["reachable"] == (r["reach_time_s"] is not None)
        if r["reachable"] and r["passive"] and not r["friction_released_energy"]:
            assert r["smc_steady_state_error_m"] < 1e-4 and r["smc_rms_error_m"] < r["p_rms_error_m"]
        assert r["meets"] == (r["why"] == "")
        if not r["meets"]:
            assert r["why"].split(":")[0] in ("unreachable", "energy-releasing friction", "controller limitation")


def test_a_failed_graph_is_one_line_and_exit_1(capsys):
    """A node graph that fails under a command (GraphError: a node died, a setpoint never arrived)
    ends the command with one error line naming it, exit code 1, no traceback."""
    from hydraulic_ros.cli.common import run_cli
    from hydraulic_ros.exceptions import GraphError

    def fails(argv):
        raise GraphError("setpoint sine published nothing in two tries of 60 s")

    assert run_cli(fails, [], prog="hydraulic-demo") == 1
    err = [ln for ln in capsys.readouterr().err.strip().splitlines() if "warning" not in ln]
    assert err == ["hydraulic-demo: error: setpoint sine published nothing in two tries of 60 s"], err
