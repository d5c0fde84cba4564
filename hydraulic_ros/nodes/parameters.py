"""ROS parameters of the nodes, declared from the core specs (no physics here).

* :func:`declare_plant_parameters` declares every plant constant of
  :data:`~hydraulic_ros.model.parameters.REFERENCE_SPECS` and ``EXTENSION_SPECS``
  with its description, unit and a FloatingPointRange, defaults from
  ``config/hydraulic_ros.yaml``; :func:`plant_parameter_validator` refuses a
  run-time change that :class:`PlantParameters` rejects (old value kept).
* :func:`controller_defaults` reads ``config/smc_controller.yaml`` (gains,
  rate, estimator settings) so the lead can retune without touching code.
* :func:`declare_gain_parameters` declares the chapter 6 gains with ranges and
  :func:`gains_from` / :func:`gain_validator` validate them through
  :meth:`SlidingModeGains.validate` (non-positive eps, lambdas <= 0 ->
  "sliding surface unstable", unknown law: refused with that reason).
"""
from __future__ import annotations

import math
import os

from rcl_interfaces.msg import SetParametersResult

from ..control.sliding_mode import GainError, SlidingModeGains
from ..model.parameters import (ALL_SPECS, SPEC_BY_NAME, ParameterError, PlantParameters, load_parameters,
                                read_parameter_file)
from .common import NodeStartupError, declare_parameter

CONTROLLER_CONFIG_NAME = "smc_controller.yaml"
GAIN_NAMES = ("lambda1", "lambda2", "eta", "eps", "switching_law", "uncertainty_bound")
ESTIMATOR_NAMES = ("velocity_estimator", "observer_bandwidth", "velocity_filter_time_constant")
# used when config/smc_controller.yaml cannot be found (installed without share/)
_FALLBACK = {"lambda1": 8.0, "lambda2": 32.0, "eta": 1.0e4, "eps": 1.0, "switching_law": "sat",
             "uncertainty_bound": 0.0, "control_rate": 1000.0, "velocity_estimator": "observer",
             "observer_bandwidth": 100.0, "velocity_filter_time_constant": 0.4, "stale_timeout_periods": 10}


def config_path(name: str) -> str | None:
    """``config/NAME`` of the source tree, or of ``share/hydraulic_ros`` in a ROS install."""
    here = os.path.dirname(os.path.abspath(__file__))
    cands = [os.path.join(here, "..", "..", "config", name)]
    try:
        from ament_index_python.packages import get_package_share_directory  # type: ignore

        cands.append(os.path.join(get_package_share_directory("hydraulic_ros"), "config", name))
    except Exception:  # noqa: BLE001 - no ament index
        pass
    for c in cands:
        if os.path.isfile(c):
            return os.path.normpath(c)
    return None


def controller_defaults() -> dict:
    """Defaults of the controller/estimator parameters (``config/smc_controller.yaml``)."""
    d = dict(_FALLBACK)
    path = config_path(CONTROLLER_CONFIG_NAME)
    if path:
        try:
            for k, v in read_parameter_file(path).items():
                if k in d:
                    d[k] = type(d[k])(v) if not isinstance(d[k], str) else str(v)
        except (ParameterError, ValueError, TypeError) as exc:
            raise NodeStartupError(f"{path}: {exc}") from None
    return d


def _spec_low(spec) -> float:
    # FloatingPointRange is closed; an open lower bound is checked by PlantParameters
    return spec.low


def declare_plant_parameters(node) -> PlantParameters:
    """Declare every plant parameter (description, unit, range) and return the validated set."""
    try:
        defaults = load_parameters()
    except ParameterError as exc:
        raise NodeStartupError(str(exc)) from None
    values = {}
    for spec in ALL_SPECS:
        hi = spec.high if math.isfinite(spec.high) else None
        values[spec.name] = declare_parameter(node, spec.name, float(defaults[spec.name]), spec.description,
                                              low=_spec_low(spec), high=hi, unit=spec.unit)
    try:
        return PlantParameters.from_dict(values, source="ROS parameters")
    except ParameterError as exc:
        raise NodeStartupError(str(exc)) from None


def plant_changes(params) -> dict:
    """The plant parameters among a list of rclpy Parameters, as name -> float."""
    return {p.name: p.value for p in params if p.name in SPEC_BY_NAME}


def validate_plant_change(current: PlantParameters, params) -> tuple[PlantParameters | None, str]:
    """(new parameters or None, reason) for a set-parameters request."""
    changes = plant_changes(params)
    if not changes:
        return current, ""
    try:
        return current.replace(**{k: float(v) for k, v in changes.items()}), ""
    except (ParameterError, TypeError, ValueError) as exc:
        return None, str(exc)


def declare_gain_parameters(node, defaults: dict) -> SlidingModeGains:
    dp = lambda *a, **k: declare_parameter(node, *a, **k)  # noqa: E731
    g = SlidingModeGains(
        lambda1=dp("lambda1", float(defaults["lambda1"]), "sliding surface coefficient of e' (eq. 6.14, > 0)", low=0.0, high=1e6, unit="1/s"),
        lambda2=dp("lambda2", float(defaults["lambda2"]), "sliding surface coefficient of e (eq. 6.14, > 0)", low=0.0, high=1e9, unit="1/s^2"),
        eta=dp("eta", float(defaults["eta"]), "reaching gain, K = uncertainty_bound + eta (eq. 6.31, > 0)", low=0.0, high=1e9, unit="m/s^3"),
        eps=dp("eps", float(defaults["eps"]), "boundary-layer thickness of sat(s/eps) (> 0)", low=0.0, high=1e6, unit="m/s^2"),
        switching_law=dp("switching_law", str(defaults["switching_law"]), "switching function: sat (boundary layer) or sgn"),
        uncertainty_bound=dp("uncertainty_bound", float(defaults["uncertainty_bound"]), "bound F on |f_hat - f| (eq. 6.31)", low=0.0, high=1e9, unit="m/s^3"),
    )
    try:
        return g.validate()
    except GainError as exc:
        raise NodeStartupError(str(exc)) from None


def gains_from(current: SlidingModeGains, params) -> SlidingModeGains:
    """``current`` with the gain parameters of ``params`` applied and validated (raises GainError)."""
    kw = {f: getattr(current, f) for f in GAIN_NAMES}
    for p in params:
        if p.name in kw:
            v = p.value
            if p.name == "switching_law":
                if not isinstance(v, str):
                    raise GainError(f"switching_law {v!r} must be a string: sgn or sat")
            elif isinstance(v, bool) or not isinstance(v, (int, float)):
                raise GainError(f"gain '{p.name}' = {v!r} must be a number")
            else:
                v = float(v)
            kw[p.name] = v
    return SlidingModeGains(**kw).validate()


def refused(reason: str) -> SetParametersResult:
    return SetParametersResult(successful=False, reason=reason)


def accepted() -> SetParametersResult:
    return SetParametersResult(successful=True)
