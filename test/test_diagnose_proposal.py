"""The diagnosis' proposal (:mod:`hydraulic_ros.diagnose.proposal`) on the project's own generator: a
term that is in the proposal's library but not in the catalogue the diagnosis is given is found and
sized, and a clean recording gets ``none`` and no proposal.

Cases (the model the diagnosis is told 10 % off in beta, Cv, alpha0, alpha2 and sigma1, rig sensors:
AR(1) pressure noise pole 0.95 and spikes, no hum; 20 s, Rosenbrock at 0.25 ms):

- **leak**: an internal laminar leak of 1e-11 m^3/(s Pa) under the proportional loop, diagnosed with
  the catalogue less every effect that can carry a flow between the chambers or bend the pressure
  replay (``LEAK_LEFT_OUT``). Measured (seeds 2-4, 2026-12-21): ``unexplained``, the proposal's first
  term ``leak_1_to_2`` at 1.193e-11, 1.189e-11, 1.043e-11 (+19.3 %, +18.9 %, +4.3 %; 95 % intervals
  +-3-4 %, which hold the truth on seed 4 only: a bias, not scatter; its cause is not measured here),
  held-out gains 1356, 1360, 697 (significance 100), the pressures' held-out NRMSE p1 0.130 -> 0.088,
  0.115 -> 0.098, 0.116 -> 0.099. Tolerance: the catalogue's 30 % (``PARAMETER_TOLERANCE``), worst
  19.3 %. The coefficient's sign is the plant's since the hydraulic columns were made the residual the
  term explains (before, a 3e-12 leak was proposed as -3.014e-12: a flow from 2 to 1).
- **small leak**: 3e-12 (the catalogue's size), the same reduced catalogue, seeds 2-6. Until
  2026-12-21 the proposal ran only behind ``unexplained``, and seeds 2, 4, 5 gave ``none`` (baseline
  block ratios p1 1.48-1.55, p2 1.75-2.46, under ``MISMATCH_RATIO`` 2.5) although the regression,
  called behind that ``none``, found the leak. It now runs behind ``none`` too, and a significant
  library term turns the verdict ``unexplained`` with it (:func:`~hydraulic_ros.diagnose.verdict.proposal_verdict`).
  Measured (2026-12-25): ``leak_1_to_2`` at 3.028e-12, 3.014e-12, 2.978e-12, 3.079e-12 on seeds 2-5
  (-0.7 to +2.6 %, each 95 % interval holding the truth, gains 153-323); seed 6 ``none`` and no
  proposal (below the regression's reach; seed 7 too). Asserted: every seed either proposes
  ``leak_1_to_2`` within 30 % with its interval holding the truth, or says ``none`` with no proposal,
  and at least 4 of the 5 propose it.
- **load spring**: 3000 N/m relaxed at 0.06 m (library term ``force_position``), seeds 2-4,
  proportional loop, diagnosed without load_spring and every catalogue effect that can take up a
  force of the position, the speed or the pressures (``SPRING_LEFT_OUT``). Until 2026-12-25 the
  proposal was a force periodic in position (40 mm, gain 207, seed 2). Mechanism, measured on seed
  2: the baseline's calibration had taken up the spring in the friction (alpha2 2372 N s/m for the
  true 828, alpha1 346 for 184), so that the spring's regression column at that calibration gained 0;
  and a force added to the residual instead of the model misfits every stick, where the LuGre
  bristles carry it (at the true friction, the true spring added to the residual raised the fit
  span's chi-square from 17657 to 34448-52605; put in the model, it lowered it to 10894). The static
  force terms are now fitted jointly with the calibration from the nominal friction, as forces in the
  model, beside a constant force (:func:`~hydraulic_ros.diagnose.proposal.joint_fit`). Measured
  (2026-12-25, seeds 2-6): ``force_position`` first on 5 of 5, -2832, -3014, -2830, -2987, -2845 N/m
  (-5.7 to +0.5 %), held-out gains 3748, 4420, 49689, 14676, 18361; seed 2's rest position 0.0598 m,
  its friction re-fitted to alpha0 80.3 (truth 80.1), alpha2 844 (828), its 95 % interval
  -2992..-2672 (just short of the truth: the other parameters 10 % off). The runner-up is a look-alike
  (the square of the position, or the 40 mm periodic force).
- **clean** (seeds 600-603), diagnosed with the leak case's reduced catalogue: ``none``, no proposal
  (the proposal now runs behind every ``none``; on the 80 recordings of ``hydraulic-bench false-alarms``,
  rig and white sensors, it proposed nothing either: 2026-12-25).
- **cubic LVDT error** ``x + c (x - x_mid)^3`` (library term ``position_cubic``), 2 mm at the run's
  farthest sample, sliding-mode loop, seeds 2-6, diagnosed without position_sensor_nonlinearity,
  position_dependent_friction, load_spring and sensor_lag (``CUBIC_LEFT_OUT``). Until 2026-12-25:
  ``none`` on seeds 2-3 (block ratios at most p1 2.07, force 1.86), ``pressure_sensor_gain`` p1 1.002
  (gain 106) on seed 4, and the regression called behind seed 2's ``none`` found no significant
  term. Mechanism as for the spring: the baseline's calibration takes part of it up; the sensor terms
  are now fitted jointly with both balances' calibration, the position corrected before them
  (solved for the true position by iteration: the error changes its own basis by 20 % at 2 mm). Measured (2026-12-25):
  ``unexplained`` with ``position_cubic`` first on seeds 2, 3, 5, 6: 95.1, 54.9, 126.7, 260.1 for the
  injected 95.8, 59.9, 128.7, 287.3 1/m^2 (-0.7, -8.4, -1.6, -9.5 %; gains 463, 474, 518, 1017); the
  runner-up ``position_quadratic``. Seed 4 still names the pressure-sensor gain (a named effect stops
  the proposal). Without the fixed point the coefficients were 23-28 % low. With the full catalogue at
  0.8 mm it is named ``position_sensor_nonlinearity`` (a quadratic about a fitted centre; gains 263,
  337: the runs visit one side of mid-stroke more than the other).
Run alone: ``pytest test/test_diagnose_proposal.py``, twenty diagnoses (63 s on 2 cores, 2026-12-25).
All diagnoses run once in a module fixture (``workers.pool_size`` processes: one under pytest-xdist).
"""
import dataclasses

import numpy as np
import pytest
from workers import pool_size

from hydraulic_ros.cli.processes import single_threaded_pool
from hydraulic_ros.diagnose.proofs import PARAMETER_TOLERANCE

SEEDS = range(2, 5)
SMALL_SEEDS = range(2, 7)
CLEAN_SEEDS = range(600, 604)
LEAK = 1e-11  # m^3/(s Pa)
SMALL_LEAK = 3e-12  # m^3/(s Pa)
SMALL_PROPOSED_AT_LEAST = 4  # of the 5 small-leak seeds (measured 4: seeds 2-5)
# with valve_asymmetry in the catalogue a 3e-12 leak is named valve_asymmetry 0.93 (seed 2)
SPRING = (3000.0, 0.06)  # N/m, relaxed at m
# the spring and every catalogue effect that can take up a force of the position, the speed or the pressures
SPRING_LEFT_OUT = ("load_spring", "payload_mass", "friction_drift", "direction_dependent_friction",
                   "position_dependent_friction", "pressure_dependent_friction", "pressure_sensor_offset",
                   "pressure_sensor_gain", "thermal_drift", "position_sensor_nonlinearity", "load_compliance")
CUBIC_MM = 2.0  # mm: a cubic LVDT error x + c (x - x_mid)^3, this large at the run's farthest sample
CUBIC_PROPOSED_AT_LEAST = 4  # of the 5 seeds (measured 4: seeds 2, 3, 5, 6)
# the sensor nonlinearity and its look-alikes (a position-dependent force or friction, a lag)
CUBIC_LEFT_OUT = ("position_sensor_nonlinearity", "position_dependent_friction", "load_spring", "sensor_lag")
LEAK_LEFT_OUT = ("internal_leakage", "valve_null_bias", "valve_deadband", "payload_mass", "thermal_drift",
                 "valve_underlap", "valve_asymmetry", "supply_pressure_drop", "entrained_air", "pressure_line")


def _run_case(args):
    """(key, report) of one generated recording, diagnosed with the reduced catalogue (worker process)."""
    from hydraulic_ros.cli.bench_diagnose import sensor_chain
    from hydraulic_ros.diagnose.effects import SHIPPED
    from hydraulic_ros.diagnose.engine import diagnose
    from hydraulic_ros.diagnose.generator import generate, model_off
    from hydraulic_ros.model.parameters import load_parameters

    kind, seed = args
    P = load_parameters()
    effects, controller = {"leak": ({"internal_leakage": LEAK}, "p"), "small_leak": ({"internal_leakage": SMALL_LEAK}, "p"),
                           "spring": ({"load_spring": SPRING}, "p"), "cubic": (None, "smc"),
                           "clean": (None, ("smc", "p")[seed % 2])}[kind]
    rec = generate(effects, duration=20.0, seed=seed, controller=controller, params=model_off(P, 0.1, seed),
                   chain=sensor_chain("rig", False))
    extra = {}
    if kind == "cubic":  # the LVDT reads x + c (x - x_mid)^3 (no catalogue effect has a cubic)
        x, x_mid = np.asarray(rec.x_p), 0.5 * P["stroke"]
        extra["c"] = c = CUBIC_MM * 1e-3 / float(np.max(np.abs(x - x_mid))) ** 3
        rec = dataclasses.replace(rec, x_p=x + c * (x - x_mid) ** 3)
    left_out = {"spring": SPRING_LEFT_OUT, "cubic": CUBIC_LEFT_OUT}.get(kind, LEAK_LEFT_OUT)
    result = diagnose(rec, P, effect_names=[n for n in SHIPPED if n not in left_out], log=lambda m: None)
    return (kind, seed), result.to_json() | extra


@pytest.fixture(scope="module")
def reports():
    jobs = ([("leak", s) for s in SEEDS] + [("small_leak", s) for s in SMALL_SEEDS] + [("spring", s) for s in SEEDS]
            + [("cubic", s) for s in SMALL_SEEDS] + [("clean", s) for s in CLEAN_SEEDS])
    with single_threaded_pool(pool_size()) as pool:
        return dict(pool.map(_run_case, jobs))


def _reports_of(reports, kind):
    return [rep for (k, _), rep in sorted(reports.items()) if k == kind]


def test_leak_outside_the_catalogue_is_proposed_and_sized(reports, record_property):
    """The verdict stays ``unexplained`` (a proposal is a hypothesis, never the verdict); ``leak_1_to_2``
    is the proposal's first term for the hydraulic balance, its held-out gain significant, its
    coefficient positive (a flow from chamber 1 to chamber 2, the plant's sign) and within 30 % of the
    injected 1e-11 (measured +4 to +19 %); the NRMSE of the pressures falls with it."""
    from hydraulic_ros.diagnose.thresholds import SIGNIFICANT_GAIN

    errors = []
    for rep in _reports_of(reports, "leak"):
        v = rep["verdict"]
        assert v["effect"] == "unexplained", v["statement"][:300]
        p = next((q for q in v["proposal"] if q["balance"] == "hydraulic p1/p2"), None)
        assert p is not None and p["term"] == "leak_1_to_2", [(q["balance"], q["term"]) for q in v["proposal"]]
        assert p["heldout_chi2_gain"] >= SIGNIFICANT_GAIN, p
        assert p["ci95"][0] > 0.0, p["ci95"]
        errors.append(p["coefficient"] / LEAK - 1.0)
        assert abs(errors[-1]) <= PARAMETER_TOLERANCE, (p["coefficient"], p["ci95"])
        assert sum(p["fit_after"].values()) < sum(p["fit_before"].values()), (p["fit_before"], p["fit_after"])
    record_property("relative_errors", errors)


def test_small_leak_below_the_block_ratios_is_proposed_or_none(reports, record_property):
    """A 3e-12 leak whose baseline block ratios stay under the mismatch threshold: the proposal, run
    behind the ``none``, finds ``leak_1_to_2`` within 30 % (its 95 % interval holding the truth) on at
    least 4 of 5 seeds; where it finds nothing the verdict stays ``none``; never another term."""
    proposed, errors = 0, []
    for rep in _reports_of(reports, "small_leak"):
        v = rep["verdict"]
        if v["effect"] == "none":
            assert v["proposal"] == [], v["proposal"]
            continue
        assert v["effect"] == "unexplained", v["statement"][:300]
        p = v["proposal"][0]
        assert (p["balance"], p["term"]) == ("hydraulic p1/p2", "leak_1_to_2"), [(q["balance"], q["term"]) for q in v["proposal"]]
        errors.append(p["coefficient"] / SMALL_LEAK - 1.0)
        assert abs(errors[-1]) <= PARAMETER_TOLERANCE and p["ci95"][0] <= SMALL_LEAK <= p["ci95"][1], p
        proposed += 1
    record_property("relative_errors", errors)
    assert proposed >= SMALL_PROPOSED_AT_LEAST, proposed


def test_load_spring_outside_the_catalogue_is_proposed_as_a_spring(reports, record_property):
    """A 3000 N/m load spring relaxed at 0.06 m, diagnosed without every catalogue effect that can take
    up a force of the position, the speed or the pressures: ``unexplained``, and the proposal's first
    term is ``force_position`` (fitted jointly with the friction calibration, as a force in the model,
    beside a constant force: :func:`~hydraulic_ros.diagnose.proposal.joint_fit`), its
    coefficient within 30 % of the spring's -3000 N/m (measured -5.6, +0.5, -5.7 % on seeds 2-4) and
    the rest position it implies, ``x_mid - constant / k``, within 2 mm of 0.06 m (measured 0.0598 m on
    seed 2); the force balance's held-out NRMSE falls with it."""
    from hydraulic_ros.diagnose.thresholds import SIGNIFICANT_GAIN
    from hydraulic_ros.model.parameters import load_parameters

    x_mid = 0.5 * load_parameters()["stroke"]  # the library's position terms are about mid-stroke
    errors, rests = [], []
    for rep in _reports_of(reports, "spring"):
        v = rep["verdict"]
        assert v["effect"] == "unexplained", v["statement"][:300]
        p = v["proposal"][0]
        assert (p["balance"], p["term"]) == ("force", "force_position"), [(q["balance"], q["term"]) for q in v["proposal"]]
        assert p["heldout_chi2_gain"] >= SIGNIFICANT_GAIN and p["ci95"][1] < 0.0, p
        errors.append(p["coefficient"] / -SPRING[0] - 1.0)
        assert abs(errors[-1]) <= PARAMETER_TOLERANCE, (p["coefficient"], p["ci95"])
        rests.append(x_mid - p["fitted_with"]["constant_force_N"] / p["coefficient"])
        assert abs(rests[-1] - SPRING[1]) <= 2e-3, rests[-1]
        assert p["fit_after"]["force"] < p["fit_before"]["force"], (p["fit_before"], p["fit_after"])
    record_property("relative_errors", errors)
    record_property("rest_positions_m", rests)


def test_cubic_position_sensor_error_is_proposed_and_sized(reports, record_property):
    """A cubic LVDT error (2 mm at the run's farthest sample, sliding-mode loop), diagnosed without the
    sensor nonlinearity and its look-alikes: on at least 4 of 5 seeds the proposal's first term is
    ``position_cubic`` (the position corrected before both balances, fitted jointly with their
    calibration), within 30 % of the injected coefficient (measured -0.7, -8.4, -1.6, -9.5 % on
    seeds 2, 3, 5, 6; seed 4 names a pressure-sensor gain of 1.002 at held-out gain 106, a look-alike
    just over the significance); no proposal names another term first."""
    proposed, errors = 0, []
    for rep in _reports_of(reports, "cubic"):
        v = rep["verdict"]
        if not v["proposal"]:
            continue
        p = v["proposal"][0]
        assert (p["balance"], p["term"]) == ("sensor", "position_cubic"), [(q["balance"], q["term"]) for q in v["proposal"]]
        errors.append(p["coefficient"] / rep["c"] - 1.0)
        assert abs(errors[-1]) <= PARAMETER_TOLERANCE, (p["coefficient"], rep["c"], p["ci95"])
        proposed += 1
    record_property("relative_errors", errors)
    assert proposed >= CUBIC_PROPOSED_AT_LEAST, proposed


def test_clean_recordings_get_none_and_no_proposal(reports):
    """Clean recordings diagnosed with the leak case's reduced catalogue: ``none`` and an empty proposal
    (the proposal runs behind the ``none`` and finds no significant term)."""
    for rep in _reports_of(reports, "clean"):
        assert rep["verdict"]["effect"] == "none", rep["verdict"]["statement"][:400]
        assert rep["verdict"]["proposal"] == []


def test_a_force_in_the_model_is_the_plants_own_load_spring():
    """``BalanceModel.with_extra_force`` (how a joint force term enters the force balance) with the
    spring's force -k (x - x0) gives the force residual of the plant model's own load_spring parameters,
    bristle states and left-out samples included (measured: 2e-13 N apart, against a 13 N rms residual
    without the spring)."""
    import numpy as np

    from hydraulic_ros.diagnose.generator import generate
    from hydraulic_ros.diagnose.model import BalanceModel
    from hydraulic_ros.diagnose.sensors import SensorArtefacts
    from hydraulic_ros.model.parameters import load_parameters

    P = load_parameters()
    m = BalanceModel(generate({"load_spring": SPRING}, duration=6.0, seed=3, controller="p"), P["stroke"])
    art = SensorArtefacts()
    x = m.kinematics(art).xs
    spring = P.replace(load_spring_stiffness=SPRING[0], load_spring_position=SPRING[1])
    pushed = m.with_extra_force(-SPRING[0] * (x - SPRING[1]))
    for span in ("fit", "val"):
        a = m.residuals(spring, art, span, ("force",))["force"]
        b = pushed.residuals(P, art, span, ("force",))["force"]
        without = m.residuals(P, art, span, ("force",))["force"]
        ok = np.isfinite(a)
        assert np.array_equal(ok, np.isfinite(b)) and ok.sum() > 1000
        assert np.max(np.abs(a[ok] - b[ok])) < 1e-6 * np.sqrt(np.mean(without[ok] ** 2))  # round-off, not physics
