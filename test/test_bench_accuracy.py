"""The accuracy sweeps behind docs/results/accuracy.md (``hydraulic-bench identify-sweep`` etc.):
the spread they print, their fixed seed ranges, one line on bad options. The sweeps themselves
are benchmarks (minutes); the suite asserts their figures on lighter seed sets in the accuracy
tests (test_identify_*, test_control_*, test_close_the_loop_in_process)."""
import math

import pytest
from cli_output import error_lines

from hydraulic_ros.cli import bench_accuracy as ba
from hydraulic_ros.cli.bench import main
from hydraulic_ros.identify.experiments import BULK_MODULUS_SINES


def test_spread_names_the_worst_seed_and_the_three_sigma_bound():
    s = ba.spread({10: 0.01, 20: -0.03, 30: 0.02, 40: math.nan})
    assert s["worst_seed"] == 20 and s["worst"] == -0.03 and s["missing"] == [40]
    assert s["min"] == -0.03 and s["max"] == 0.02 and s["mean"] == pytest.approx(0.0)
    sd = math.sqrt((0.01 ** 2 + 0.03 ** 2 + 0.02 ** 2) / 2)
    assert s["sd"] == pytest.approx(sd) and s["bound_3sd"] == pytest.approx(3 * sd)
    d = ba.spread({1: 0.8, 2: 0.9}, worst="min")  # a figure that must be large: the least is the worst
    assert d["worst_seed"] == 1 and d["low_3sd"] == pytest.approx(0.85 - 3 * math.sqrt(0.005))
    assert ba.spread({1: 0.8, 2: 0.9}, worst="max")["worst_seed"] == 2 and ba.spread({})["missing"] == []


def test_seed_ranges_share_no_noise():
    """An experiment of k recordings seeds them seed .. seed + k - 1 (a cycle: 3 runs): the sweeps'
    seeds are spaced wider than that."""
    f = ba.seed_range("friction", 10)
    assert f[0] == 500 and min(b - a for a, b in zip(f, f[1:])) >= 22  # 22 valve steps
    b = ba.seed_range("fluid", 10)
    assert min(y - x for x, y in zip(b, b[1:])) >= len(BULK_MODULUS_SINES)
    c = ba.seed_range("cycle", 5)
    assert c[0] == 1 and min(y - x for x, y in zip(c, c[1:])) >= 3


@pytest.mark.parametrize("argv,fragment", [
    (["close-loop-sweep", "--seeds", "0"], "--seeds must be 1..50"),
    (["close-loop-sweep", "--sigma1", "soft"], "--sigma1 must be a number"),
    (["close-loop-sweep", "--sigma1", "-3"], "--sigma1 must be > 0"),
    (["close-loop-sweep", "--identification-eta", "0"], "--identification-eta must be > 0"),
    (["close-loop-sweep", "--effects", "none,warp_drive"], "unknown warp_drive"),
    (["identify-sweep", "--shared-recordings", "/nonexistent/recordings"], "/nonexistent/recordings"),
])
def test_bad_options_one_line(argv, fragment, capsys):
    assert main(argv) == 2
    err = error_lines(capsys.readouterr().err)
    assert len(err) == 1 and fragment in err[0], err
