"""From diagnosis to a better controller on the running graph (``hydraulic-demo --close-the-loop EFFECT``).

One cycle, on the lockstep graph (:class:`~.graph_demo.LockstepGraph`: plant_sim and
smc_controller as separate processes over DDS, deterministic; the friction_estimator node is
left out: the controller runs its own estimator, that node only serves plots):

1. plant_sim starts with the effect hidden in it: ``config/effects/EFFECT.yaml`` (keyed
   ``/**/plant_sim``) sets plant_sim's true plant or sensor chain only; the controller's
   model is the package configuration. ``none`` hides nothing.
2. **before**: the thesis step (20 mm from 50 mm, 4 s) and the thesis sine (20 mm,
   0.5 rad/s, 12 s) with the controller's gains as they are.
3. **identification run**: the same references with the reaching gain ``eta`` lowered to
   ``identification_eta`` (default 1000 m/s^3, the diagnosis generator's gain): with the
   thesis' 1e4 the loop chatters between the valve's limits and the diagnosis calls even a
   recording without any effect ``unexplained`` (docs/results/diagnosis.md, "Closing the loop"). Recorded over
   DDS (joint_states, chamber pressures, the controller's diagnostics for u and x_ref) and
   written as a CSV recording.
4. ``hydraulic-diagnose RECORDING --params MODEL --write-params FILE`` (the command itself).
5. If the verdict is ``none`` or names an effect, the written file is loaded into the running
   controller through its parameter services,
   in one atomic request (all or nothing: a file that fails validation is refused and the
   old model stays), with the gains restored; keys the controller does not declare (mains
   hum, the LVDT lag, ...) are listed as not loaded. After ``ambiguous`` or ``unexplained``
   nothing is loaded (the recalibration was fitted beside an unexplained mismatch) and the
   diagnosis' separating test is printed.
6. **after**: the same references again.
7. If the after run tracks clearly worse than the before run (sine RMS above
   :data:`ROLLBACK_RATIO` times it), the old parameters are put back and the result says so
   (``kept`` false): a compensation that harms this rig is not left in the controller.

Between runs the piston returns to the start (setpoint 50 mm, 1.5 s). Result:
:class:`CycleResult` (``to_json()``, ``plot()``).
"""
from __future__ import annotations

import json
import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass, field

import numpy as np

from ..exceptions import GraphError
from .graph_demo import SINE, STEP, LockstepGraph, sine_metrics, sine_reference, step_metrics

START = 0.05  # m, the thesis step's start
TARGET = START + STEP  # m, its target
SINE_OFFSET = TARGET - SINE["amplitude"] * math.sin(SINE["phase"])  # the sine starts at the step's target
STEP_DURATION = 4.0  # s
SINE_DURATION = 12.0  # s
RETURN_DURATION = 1.5  # s at the start position between runs (the 15.5 mm move back settles in ~1 s)
IDENTIFICATION_ETA = 1000.0  # m/s^3
MAX_SPEED = 1.0  # simulated s per wall s: a free-running lockstep graph outruns the Python recorder on a busy
# machine (measured: 202 diagnostics lost in a row with two graphs on 2 cores; 999 of p1 under pytest-xdist at 1.5)
CONTROLLER = "smc_controller"
UNSETTLED = ("ambiguous", "unexplained")  # verdicts after which the cycle loads nothing
ROLLBACK_RATIO = 1.25
"""The after run's sine RMS over the before run's above which the old parameters are put back: on
the thesis plant the sine error is a stick-slip limit cycle whose RMS varies by +-15 % between
otherwise equal runs (in process, four noise seeds: 0.88-1.15 mm), so a smaller rise is noise."""


def effect_names() -> tuple[str, ...]:
    """``none`` and every effect that ships a ``config/effects/EFFECT.yaml``."""
    from ..model.parameters import default_config_path

    folder = os.path.dirname(default_config_path("effects/valve_null_bias.yaml"))
    return ("none",) + tuple(sorted(f[:-5] for f in os.listdir(folder) if f.endswith(".yaml")))


def effect_parameters(effect: str) -> dict:
    """plant_sim's parameters that hide ``effect`` ({} for ``none``); one line naming an unknown effect.

    Parameters
    ----------
    effect : str
        Effect name.

    Returns
    -------
    dict
        Parameter name -> value (SI units).

    Raises
    ------
    CliError
        For an unknown effect.
    """
    from ..exceptions import CliError
    from ..model.parameters import ParameterError, default_config_path, read_parameter_file

    if effect == "none":
        return {}
    try:
        return read_parameter_file(default_config_path(f"effects/{effect}.yaml"))
    except ParameterError:
        raise CliError(f"--close-the-loop {effect}: unknown effect; known: {', '.join(effect_names())}") from None


@dataclass
class CycleResult:
    """One close-the-loop cycle. Tracking figures: ``{"step": step_metrics, "sine": sine_metrics}``
    (m); ``verdict`` the diagnosis' verdict object; ``loaded_params`` name -> {old, new} of what was
    loaded into the controller; ``not_loaded`` name -> reason."""

    effect: str
    hidden: dict
    verdict: dict
    loaded_params: dict
    not_loaded: dict
    refused: str | None
    kept: bool
    before: dict
    after: dict
    identification: dict
    files: dict
    wall_time_s: float
    series: dict = field(default_factory=dict, repr=False)

    def improvement(self) -> float:
        """Relative drop of the sine tracking RMS error, after against before (0.3 = 30 % lower)."""
        return 1.0 - self.after["sine"]["rms_error_m"] / self.before["sine"]["rms_error_m"]

    def to_json(self) -> dict:
        """JSON-able cycle: effect, verdict, loaded/refused parameters, tracking errors before and after
        [m], the sine RMS drop [1], files and the wall time [s].
        """
        flat = lambda m: {"rms_error_m": m["sine"]["rms_error_m"], "max_error_m": m["sine"]["max_error_m"],  # noqa: E731
                          "step": m["step"]}
        return {"effect": self.effect, "hidden_in_plant_sim": self.hidden, "verdict": self.verdict,
                "loaded_params": self.loaded_params, "not_loaded": self.not_loaded, "refused": self.refused,
                "kept": self.kept, "before": flat(self.before), "after": flat(self.after),
                "sine_rms_drop": self.improvement(), "identification_run": self.identification, "files": self.files,
                "wall_time_s": self.wall_time_s}

    def plot(self, path: str) -> str | None:
        """Both runs on one figure (position and error over the run): ``path`` (PNG), or None
        without matplotlib."""
        try:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
        except Exception:  # noqa: BLE001 - plots are optional
            return None
        t, ref = self.series["t"], self.series["x_ref"]
        fig, ax = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True)
        ax[0].plot(t, ref * 1e3, "k--", lw=1, label="reference")
        for name, colour in (("before", "tab:red"), ("after", "tab:green")):
            x = self.series[name]
            m = getattr(self, name)
            ax[0].plot(t, x * 1e3, color=colour, lw=1, label=f"{name}: sine RMS {m['sine']['rms_error_m'] * 1e3:.3f} mm")
            ax[1].plot(t, (ref - x) * 1e3, color=colour, lw=0.8, label=name)
        ax[0].set_ylabel("x_p [mm]")
        ax[0].legend(loc="best", fontsize=8)
        late = t >= STEP_DURATION + 1.0
        worst = max(float(np.max(np.abs(ref - self.series[n])[late])) for n in ("before", "after")) if late.any() else 1.0
        ax[1].set_ylim(-1.3e3 * worst, 1.3e3 * worst)  # the sine's errors (the step's 20 mm start is off the scale)
        ax[1].set_ylabel("error [mm]")
        ax[1].set_xlabel("time in the run [s] (step, then sine from 4 s)")
        ax[1].legend(loc="best", fontsize=8)
        # the effect's own parameters first, then the recalibrated ones
        recal = set(self.verdict.get("recalibrated", ())) | {"beta", "Cv", "alpha0", "alpha1", "alpha2", "sigma1"}
        names = sorted(self.loaded_params, key=lambda k: k in recal)
        loaded = ", ".join(f"{k} {self.loaded_params[k]['new']:.4g}" for k in names[:4]) or "nothing"
        fig.suptitle(f"close the loop: {self.effect} hidden in plant_sim, verdict {self.verdict.get('effect')}\n"
                     f"loaded into smc_controller: {loaded}{' ...' if len(names) > 4 else ''}"
                     + ("" if self.kept else " (rolled back: after tracked worse)"), fontsize=9)
        fig.tight_layout()
        fig.savefig(path, dpi=100)
        plt.close(fig)
        return path


def _run_references(g: LockstepGraph, t0: float) -> tuple[float, float]:
    """The thesis step, then the thesis sine, from simulated time t0 (the piston near START);
    returns (t0, t_end)."""
    g.hold(TARGET)
    g.run_to(t0 + STEP_DURATION)
    sine = g.start_sine(["--amplitude", repr(SINE["amplitude"]), "--omega", repr(SINE["omega"]), "--phase",
                         repr(SINE["phase"]), "--offset", repr(SINE_OFFSET), "--duration", repr(SINE_DURATION),
                         "--rate", "1000"])  # returns once the controller acknowledged its first samples
    t_end = t0 + STEP_DURATION + SINE_DURATION
    g.run_to(t_end)
    sine.stop()  # its sine has ended (the trajectory times out at the controller): no more setpoints from it
    return t0, t_end


def _return_to_start(g: LockstepGraph, t: float) -> float:
    g.hold(START)
    g.run_to(t + RETURN_DURATION)
    return t + RETURN_DURATION


def _tracking(g: LockstepGraph, t0: float, t_end: float, sensor=None) -> tuple[dict, np.ndarray, np.ndarray]:
    """Tracking of one run from its recording; ``sensor``: SensorArtefacts whose LVDT nonlinearity is
    undone on the recorded position first (None: as measured)."""
    rec = g.recording(t0, t_end)
    return tracking_metrics(rec.t, rec.x_p if sensor is None else sensor.true_position(rec.x_p))


def judged_position(loaded: dict):
    """The LVDT correction a cycle judges both runs with: the diagnosed nonlinearity the controller was
    given (``position_sensor_quadratic`` and ``position_sensor_centre`` of ``loaded``), undone on the
    recorded positions before and after alike; None when nothing of the position sensor was loaded.

    A rig has only the measured position; with a nonlinear LVDT the compensated controller puts the
    *true* piston on the reference, so its measured error grows by the nonlinearity itself (-0.6 1/m
    at 20 mm from the centre: 0.24 mm) and the cycle, judging the measurement, rolled back a right
    compensation (sine RMS 0.043 -> 0.384 mm as measured). Judged on the corrected position, both runs
    are compared where the diagnosis says the piston is.

    Parameters
    ----------
    loaded : dict
        Parameter name -> {"old", "new"} as loaded into the controller.

    Returns
    -------
    SensorArtefacts or None
        The correction.
    """
    from ..model.sensors import SensorArtefacts

    pos = {k: v["new"] for k, v in loaded.items() if k in ("position_sensor_quadratic", "position_sensor_centre")}
    return SensorArtefacts.from_parameters(pos) if pos else None


def tracking_metrics(t, x_p) -> tuple[dict, np.ndarray, np.ndarray]:
    """({"step", "sine"} metrics, x_p, reference) of one run of the references (t from 0).

    Parameters
    ----------
    t : array_like
        Times [s].
    x_p : array_like
        Piston position [m].

    Returns
    -------
    tuple
        (metrics: step times [s] and errors [m], sine errors [m]; x_p [m]; reference [m]).
    """
    t, x = np.asarray(t, float), np.asarray(x_p, float)
    ms = t < STEP_DURATION - 1e-9
    ref = np.where(ms, TARGET, sine_reference(t, STEP_DURATION, SINE_OFFSET))
    return ({"step": step_metrics(t[ms], x[ms], START, TARGET), "sine": sine_metrics(t[~ms], x[~ms], ref[~ms])}, x, ref)


def load_into_controller(g: LockstepGraph, path: str) -> tuple[dict, dict, str | None]:
    """Load the parameter file ``path`` into the running controller in one atomic request.
    Returns (loaded {name: {old, new}}, not_loaded {name: reason}, refused reason or None); only
    values that differ from the controller's are sent, keys it does not declare are not.

    Parameters
    ----------
    g : LockstepGraph
        The running graph.
    path : str
        Parameter file (SI units).

    Returns
    -------
    tuple
        (loaded, not_loaded, refused).
    """
    from .param import file_parameters, from_parameter_value, get_parameters, list_parameters, set_parameters

    target = g.node_name(CONTROLLER)
    values = {k: from_parameter_value(v) for k, v in file_parameters(path, target).items()}
    declared = set(list_parameters(g.node, target, timeout=10.0, executor=g.ex))
    not_loaded = {k: "smc_controller does not declare it (not compensated)" for k in values if k not in declared}
    wanted = {k: v for k, v in values.items() if k in declared}
    current = get_parameters(g.node, target, list(wanted), timeout=10.0, executor=g.ex)
    for k, v in wanted.items():  # rclpy's YAML reader gives 2.0e-05 as the string '2e-05' (the nodes accept both)
        if isinstance(v, str) and isinstance(current.get(k), float):
            try:
                wanted[k] = float(v)
            except ValueError:
                pass
    change = {k: v for k, v in wanted.items() if current.get(k) != v}
    if not change:
        return {}, not_loaded, None
    ok, reason = set_parameters(g.node, target, change, timeout=10.0, executor=g.ex, atomic=True)[0]
    if not ok:
        return {}, not_loaded, reason
    return {k: {"old": current.get(k), "new": v} for k, v in change.items()}, not_loaded, None


def _model_file(folder: str, controller_params: dict) -> str:
    """The controller's model (package configuration plus overrides) as the diagnosis' --params file."""
    from ..model.parameters import load_parameters, write_parameter_file

    p = load_parameters()
    over = {k: v for k, v in controller_params.items() if k in p.to_dict()}
    path = os.path.join(folder, "controller_model.yaml")
    write_parameter_file(path, {**p.to_dict(), **over}, header="the controller's model at the start of the cycle")
    return path


def run_close_the_loop(effect: str, out_dir: str | None = None, *, sigma1: float | None = None,
                       identification_eta: float = IDENTIFICATION_ETA, plots: bool = True, noise_seed: int = 1,
                       max_speed: float = MAX_SPEED, log=None) -> CycleResult:
    """One cycle (module docstring). ``sigma1`` [N s/m] sets the bristle damping of the plant and
    of the controller's model alike (a rig with other seals; None: the configuration's 1e4, which is
    22.5x the LuGre passivity bound). ``out_dir`` receives the recording, the diagnosis report, the
    written parameter file, ``close_the_loop.json`` and the figure.

    Parameters
    ----------
    effect : str
        Effect hidden in plant_sim.
    out_dir : str, optional
        Output folder (None: a temporary one).
    sigma1 : float, optional
        Bristle damping [N s/m].
    identification_eta : float, optional
        Reaching gain of the identification run [m/s^3].
    plots : bool, optional
        Write the figure.
    noise_seed : int, optional
        Sensor noise seed.
    max_speed : float, optional
        Largest real-time factor of the lockstep run [1].
    log : callable, optional
        Progress lines.

    Returns
    -------
    CycleResult
        The cycle.

    Raises
    ------
    CliError, GraphError
        For an unknown effect or a graph that fails.
    """
    from ..recording import write_recording_csv

    log, t_wall, hidden, out_dir, common = _start(effect, out_dir, sigma1, log)
    plant = {"initial_position": START, "sensor_noise": True, "noise_seed": int(noise_seed),
             "lockstep_max_speed": float(max_speed), **common, **hidden}
    model_file = _model_file(out_dir, common)
    os.makedirs(os.path.join(out_dir, "logs"), exist_ok=True)
    with LockstepGraph(os.path.join(out_dir, "logs"), plant_params=plant, controller_params=dict(common),
                       with_estimator=False) as g:
        gains_eta = g.get_param(CONTROLLER, "eta")
        log(f"[close-the-loop] {effect}: hidden in plant_sim {hidden or 'nothing'}; before run (eta {gains_eta:g})")
        b0, b1 = _run_references(g, 0.0)
        t = _return_to_start(g, b1)
        log(f"[close-the-loop] identification run (eta {identification_eta:g}), recorded over DDS")
        ok, why = g.set_param(CONTROLLER, "eta", float(identification_eta))
        if not ok:
            raise GraphError(f"smc_controller refused eta {identification_eta:g}: {why}")
        i0, i1 = _run_references(g, t)
        rec = g.recording(i0, i1, source=f"lockstep graph, {effect} hidden")
        rec_path = os.path.join(out_dir, "identification_run.csv")
        write_recording_csv(rec, rec_path)
        ok, why = g.set_param(CONTROLLER, "eta", float(gains_eta))
        if not ok:
            raise GraphError(f"smc_controller refused eta {gains_eta:g}: {why}")
        t = _return_to_start(g, i1)
        log("[close-the-loop] hydraulic-diagnose --write-params (the graph waits)")
        verdict, written = _diagnose(rec_path, model_file, out_dir, plots)
        if verdict.get("effect") in UNSETTLED:
            loaded, not_loaded, refused = {}, _unsettled(verdict), None
        else:
            loaded, not_loaded, refused = load_into_controller(g, written)
        log(f"[close-the-loop] verdict {verdict.get('effect')}; loaded {len(loaded)} parameter(s) into {CONTROLLER}"
            + (f"; REFUSED: {refused}" if refused else ""))
        a0, a1 = _run_references(g, t)
        sensor = judged_position(loaded)
        if sensor is not None:
            log("[close-the-loop] tracking judged on the positions with the diagnosed LVDT nonlinearity undone")
        before, x_before, ref = _tracking(g, b0, b1, sensor)
        ident, _, _ = _tracking(g, i0, i1, sensor)
        after, x_after, _ = _tracking(g, a0, a1, sensor)
        kept = True
        if loaded and after["sine"]["rms_error_m"] > ROLLBACK_RATIO * before["sine"]["rms_error_m"]:
            kept = False
            old = {k: v["old"] for k, v in loaded.items()}
            from .param import set_parameters

            ok, why = set_parameters(g.node, g.node_name(CONTROLLER), old, timeout=10.0, executor=g.ex, atomic=True)[0]
            log(f"[close-the-loop] after tracks worse than before: old parameters restored ({'ok' if ok else why})")
    return _result(effect, hidden, verdict, loaded, not_loaded, refused, kept, (before, x_before, ref),
                   (after, x_after), ident, out_dir, rec_path, written, model_file, t_wall, plots)


def _start(effect, out_dir, sigma1, log):
    """(log, wall start, hidden effect parameters, output folder, parameters common to plant and model)."""
    hidden = effect_parameters(effect)
    out_dir = out_dir or tempfile.mkdtemp(prefix=f"close_the_loop_{effect}_")
    os.makedirs(out_dir, exist_ok=True)
    return (log or (lambda m: print(m, file=sys.stderr, flush=True)), time.monotonic(), hidden, out_dir,
            {} if sigma1 is None else {"sigma1": float(sigma1)})


def _diagnose(rec_path: str, model_file: str, out_dir: str, plots: bool) -> tuple[dict, str]:
    """The diagnosis of the identification run through the library (what ``hydraulic-diagnose REC
    --params MODEL --out DIR/diagnosis --write-params DIR/diagnosed_params.yaml`` does): (verdict as
    in report.json, written parameter file)."""
    from ..diagnose.engine import MIN_DURATION, diagnose
    from ..model.parameters import load_parameters
    from ..recording import read_recording
    from .diagnose import write_outputs

    written = os.path.join(out_dir, "diagnosed_params.yaml")
    rec = read_recording(rec_path, min_duration_s=MIN_DURATION, regularise=True)
    result = diagnose(rec, load_parameters(model_file), log=lambda m: print(m, file=sys.stderr, flush=True))
    write_outputs(result, os.path.join(out_dir, "diagnosis"), written, source=rec_path, plots=plots)
    return result.to_json()["verdict"], written


def _unsettled(verdict: dict) -> dict:
    # no single explanation: the recalibration was fitted beside an unexplained mismatch and is biased
    # by it (measured: a hidden p1 offset, ambiguous with a gain error; loading the recalibration alone
    # raised the sine RMS 22 -> 59 um), so nothing is loaded
    return {"(all)": f"verdict {verdict.get('effect')}: nothing loaded; "
                     + (verdict.get("separating_test") or "see the diagnosis report")}


def _result(effect, hidden, verdict, loaded, not_loaded, refused, kept, before_run, after_run, ident, out_dir,
            rec_path, written, model_file, t_wall, plots) -> CycleResult:
    before, x_before, ref = before_run
    after, x_after = after_run
    n = min(x_before.size, x_after.size)
    res = CycleResult(effect=effect, hidden=hidden, verdict=verdict, loaded_params=loaded, not_loaded=not_loaded,
                      refused=refused, kept=kept, before=before, after=after, identification=ident,
                      files={"recording": rec_path, "diagnosis": os.path.join(out_dir, "diagnosis"),
                             "written_params": written, "controller_model": model_file},
                      wall_time_s=time.monotonic() - t_wall,
                      series={"t": np.arange(n) * 1e-3, "x_ref": ref[:n], "before": x_before[:n], "after": x_after[:n]})
    if plots:
        res.files["figure"] = res.plot(os.path.join(out_dir, "close_the_loop.png"))
    with open(os.path.join(out_dir, "close_the_loop.json"), "w", encoding="utf-8") as fh:
        json.dump(res.to_json(), fh, indent=2, default=str)
    return res


def summary_lines(res: CycleResult) -> list[str]:
    """Report lines of a close-the-loop cycle.

    Parameters
    ----------
    res : CycleResult
        The cycle.

    Returns
    -------
    list of str
        Effect, verdict, what was loaded or refused, and the sine and step errors before and after [mm].
    """
    b, a = res.before["sine"], res.after["sine"]
    lines = [f"effect hidden in plant_sim: {res.effect} {res.hidden or ''}".rstrip(),
             f"diagnosis verdict: {res.verdict.get('effect')}: {res.verdict.get('statement', '')[:160]}",
             "loaded into smc_controller: " + (", ".join(f"{k} {v['old']!r} -> {v['new']!r}" for k, v in
                                                          res.loaded_params.items()) or "nothing")]
    if res.refused:
        lines.append(f"the controller REFUSED the file (old model kept): {res.refused}")
    if res.not_loaded:
        lines.append("not loaded: " + ", ".join(f"{k} ({v})" for k, v in res.not_loaded.items()))
    lines += [f"sine tracking before: RMS {b['rms_error_m'] * 1e3:.3f} mm, max {b['max_error_m'] * 1e3:.3f} mm",
              f"sine tracking after:  RMS {a['rms_error_m'] * 1e3:.3f} mm, max {a['max_error_m'] * 1e3:.3f} mm "
              f"({res.improvement() * 100:+.0f} % lower)",
              f"step steady-state error before {res.before['step']['steady_state_error_m'] * 1e3:.3f} mm, after "
              f"{res.after['step']['steady_state_error_m'] * 1e3:.3f} mm"]
    if not res.kept:
        lines.append("after tracked worse than before: the old parameters were put back")
    return lines


def run_close_the_loop_in_process(effect: str, out_dir: str | None = None, *, sigma1: float | None = None,
                                  identification_eta: float = IDENTIFICATION_ETA, plots: bool = False,
                                  noise_seed: int = 1, log=None) -> CycleResult:
    """The same cycle with the graph replaced by its in-process twin (``simulate_closed_loop``: the
    numba estimator and law the nodes run, the plant simulator plant_sim steps; the graph and the
    in-process run agree to ~1e-6 m, ``graph_demo``). The same references, identification gain,
    diagnosis command, decisions (nothing loaded after ``ambiguous``/``unexplained``, roll-back
    above :data:`ROLLBACK_RATIO`); the load is the validated ``PlantParameters`` of the written file
    (what the controller's atomic request checks). The sensor chain here is what the simulator's
    SensorModel has: pressure offsets and a first-order LVDT lag (a pressure gain error needs the
    graph); the controller's pressure correction lives in the node, so written sensor keys are
    reported as not loaded. For the suite: a cycle in ~25 s of CPU instead of ~70 s.

    Parameters
    ----------
    effect : str
        Effect hidden in the plant.
    out_dir : str, optional
        Output folder (None: a temporary one).
    sigma1 : float, optional
        Bristle damping [N s/m].
    identification_eta : float, optional
        Reaching gain of the identification run [m/s^3].
    plots : bool, optional
        Write the figure.
    noise_seed : int, optional
        Sensor noise seed.
    log : callable, optional
        Progress lines.

    Returns
    -------
    CycleResult
        The cycle.
    """
    from ..control.references import Sine
    from ..exceptions import CliError, ParameterError
    from ..model.parameters import PARAMETER_NAMES, PlantParameters, load_parameters, read_parameter_file
    from ..model.sensors import SENSOR_PARAMETERS, SensorArtefacts
    from ..nodes.smc_controller import default_gains
    from ..recording import Recording, write_recording_csv
    from ..sim.closed_loop import SensorModel, simulate_closed_loop

    log, t_wall, hidden, out_dir, common = _start(effect, out_dir, sigma1, log)
    model = load_parameters().replace(**common)
    plant = model.replace(**{k: v for k, v in hidden.items() if k in PARAMETER_NAMES})
    art = SensorArtefacts.from_parameters({k: v for k, v in hidden.items() if k in SENSOR_PARAMETERS})
    if art.gain_p1 != 1.0 or art.gain_p2 != 1.0 or art.position_lag_order != 1:
        raise CliError(f"{effect}: a pressure gain error or a second-order LVDT lag needs the graph (run_close_the_loop)")
    sensors = SensorModel.typical(offset_p1=art.offset_p1, offset_p2=art.offset_p2, position_lag=art.position_lag)
    model_file = _model_file(out_dir, common)
    gains = default_gains()
    ref = Sine(offset=SINE_OFFSET, t0=STEP_DURATION, **SINE)  # holds the step target before t0: the raw step
    duration = STEP_DURATION + SINE_DURATION

    def run(g, m, seed):
        return simulate_closed_loop(plant, g, ref, duration, initial_position=START, n_sub=2, model_params=m,
                                    sensors=sensors, seed=seed)

    log(f"[close-the-loop in process] {effect}: hidden {hidden or 'nothing'}")
    rb = run(gains, model, noise_seed)
    ri = run(gains.replace(eta=float(identification_eta)), model, noise_seed + 1)
    rec = Recording(t=ri.t, u=ri["u"], x_v=ri["x_v"], x_p=ri["x_p"], p1=ri["p1"], p2=ri["p2"], x_ref=ri["x_ref"],
                    source=f"in-process twin, {effect} hidden")
    rec_path = os.path.join(out_dir, "identification_run.csv")
    write_recording_csv(rec, rec_path)
    verdict, written = _diagnose(rec_path, model_file, out_dir, plots)
    refused = None
    if verdict.get("effect") in UNSETTLED:
        loaded, not_loaded, new_model = {}, _unsettled(verdict), model
    else:
        values = read_parameter_file(written)
        not_loaded = {k: "a sensor correction (smc_controller applies it; not in the in-process twin)"
                      for k in values if k in SENSOR_PARAMETERS}
        not_loaded.update({k: "not a model parameter" for k in values
                           if k not in PARAMETER_NAMES and k not in SENSOR_PARAMETERS})
        try:
            new_model = PlantParameters.from_dict({**model.to_dict(), **{k: v for k, v in values.items()
                                                                          if k in PARAMETER_NAMES}}, source=written)
            loaded = {k: {"old": model[k], "new": new_model[k]} for k in PARAMETER_NAMES if new_model[k] != model[k]}
        except ParameterError as exc:
            loaded, new_model, refused = {}, model, str(exc)
    ra = run(gains, new_model, noise_seed + 2)
    before = tracking_metrics(rb.t, rb["x_p_true"])
    after = tracking_metrics(ra.t, ra["x_p_true"])
    ident = tracking_metrics(ri.t, ri["x_p_true"])[0]
    kept = not (loaded and after[0]["sine"]["rms_error_m"] > ROLLBACK_RATIO * before[0]["sine"]["rms_error_m"])
    return _result(effect, hidden, verdict, loaded, not_loaded, refused, kept, before, after[:2], ident, out_dir,
                   rec_path, written, model_file, t_wall, plots)
