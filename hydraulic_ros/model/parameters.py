"""Validated plant parameter sets (design page `docs/design/plant_model.md`).

A :class:`PlantParameters` holds every constant of the reference model in SI
units. It is built from a dict or from a ROS parameter file (``/**:
ros__parameters:`` layout, the file the nodes load with ``--params-file``) and
refuses, with one line naming the key and the allowed range, a missing key, a
NaN, a non-positive volume, mass or bulk modulus, or geometry that lets a
chamber volume reach zero within the stroke.

Besides the reference model, a parameter set carries *extension* parameters
(leakage, valve deadband, ...). They default to the neutral value, so the
reference model is what runs unless a file or the diagnosis tool sets them.
The numba kernels take the set as a flat float64 array; the ``IDX_*``
constants name its slots.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from ..exceptions import ParameterError  # noqa: F401 - re-exported
from .passivity import check_passivity


@dataclass(frozen=True)
class Spec:
    """One plant parameter: name, unit, meaning and allowed range.

    Attributes
    ----------
    name : str
        Parameter name (key in the parameter file).
    unit : str
        SI unit text, e.g. ``"N s/m"`` (empty for dimensionless).
    description : str
        What the parameter is.
    low, high : float
        Allowed range, in the parameter's unit (``high`` may be ``inf``).
    low_open : bool
        True: the value must be > ``low`` (not >=).
    default : float or None
        Value used when the file omits it; None: required.
    """

    name: str
    unit: str
    description: str
    low: float
    high: float
    low_open: bool = False  # True: value must be > low (not >=)
    default: float | None = None  # None: required

    def range_text(self) -> str:
        """Allowed range as text for error messages, e.g. ``"> 0 and <= 1 m"``."""
        lo = f"> {self.low:g}" if self.low_open else f">= {self.low:g}"
        hi = "" if math.isinf(self.high) else f" and <= {self.high:g}"
        unit = f" {self.unit}" if self.unit else ""
        return f"{lo}{hi}{unit}"


INF = math.inf

# Reference model: required keys (design page table). Order fixes array slots.
REFERENCE_SPECS = (
    Spec("bore_diameter", "m", "cylinder bore (thesis table 2.1)", 0.0, 1.0, True),
    Spec("rod_diameter", "m", "piston rod diameter (table 2.1)", 0.0, 1.0),
    Spec("stroke", "m", "stroke length L (table 2.1)", 0.0, 10.0, True),
    Spec("mass", "kg", "moving mass of piston and rod m (table 2.1)", 0.0, 1e5, True),
    Spec("gravity", "m/s^2", "gravitational acceleration g", 0.0, 20.0),
    Spec("dead_volume_1", "m^3", "dead volume of chamber 1 (cap side) at x_p = 0", 0.0, 1.0, True),
    Spec("dead_volume_2", "m^3", "dead volume of chamber 2 (rod side) at x_p = L", 0.0, 1.0, True),
    Spec("beta", "Pa", "effective bulk modulus (thesis 3.5)", 0.0, 1e11, True),
    Spec("Cv", "m^3/(s V sqrt(Pa))", "valve flow coefficient (thesis 3.5)", 0.0, 1e-3, True),
    Spec("supply_pressure", "Pa", "supply pressure Ps (thesis 2.5)", 0.0, 1e9, True),
    Spec("tank_pressure", "Pa", "tank pressure Pt", 0.0, 1e9),
    Spec("tau", "s", "valve time constant (eq. 3.2)", 0.0, 10.0, True),
    Spec("tau_d", "s", "valve delay as a Pade lag (eq. 3.5-3.6)", 0.0, 10.0, True),
    Spec("u_max", "V", "valve command saturation", 0.0, 1e3, True),
    Spec("dP0", "Pa", "orifice square-root regularisation (numerical)", 0.0, 1e6, True),
    Spec("alpha0", "N", "Coulomb friction (table 5.1)", 0.0, 1e7),
    Spec("alpha1", "N", "Stribeck friction (table 5.1)", 0.0, 1e7),
    Spec("alpha2", "N s/m", "viscous friction (table 5.1)", 0.0, 1e9),
    Spec("v_s", "m/s", "Stribeck velocity (table 5.1)", 0.0, 10.0, True),
    Spec("sigma0", "N/m", "LuGre bristle stiffness (thesis 5.3)", 0.0, 1e12, True),
    Spec("sigma1", "N s/m", "LuGre bristle damping (thesis 5.3, 5.4)", 0.0, 1e9),
    Spec("k_stop", "N/m", "end-stop stiffness (assumed)", 0.0, 1e12),
    Spec("c_stop", "N s/m", "end-stop damping (assumed)", 0.0, 1e9),
)

# Extensions: neutral defaults, so the reference model is unchanged unless set.
EXTENSION_SPECS = (
    Spec("leakage_coefficient", "m^3/(s Pa)", "laminar leak across the piston q = c*(p1-p2)", 0.0, 1e-6, default=0.0),
    Spec("deadband_width", "V", "spool overlap: no flow while |x_v| < width", 0.0, 10.0, default=0.0),
    Spec("asymmetry_ratio", "", "flow gain for x_v < 0 over that for x_v > 0", 0.0, 10.0, True, default=1.0),
    Spec("supply_droop", "Pa s/m^3", "supply pressure sag per unit flow drawn", 0.0, 1e14, default=0.0),
    Spec("air_fraction", "", "entrained air volume fraction at atmospheric pressure", 0.0, 1.0, default=0.0),
    Spec("friction_position_gradient", "1/m", "relative change of alpha0, alpha1 per metre from mid-stroke", -100.0, 100.0, default=0.0),
    Spec("friction_drift_rate", "1/s", "relative change of alpha0, alpha1 per second of run time", -1.0, 1.0, default=0.0),
    Spec("valve_delay", "s", "pure transport delay between command and valve", 0.0, 1.0, default=0.0),
    Spec("valve_null_bias", "V", "spool position of the valve's hydraulic null: flow as if x_v - bias", -10.0, 10.0, default=0.0),
    Spec("friction_direction_ratio", "", "friction (alpha0, alpha1, alpha2) moving down (v < 0) over moving up", 0.0, 10.0, True, default=1.0),
    Spec("friction_bump_height", "", "relative rise of alpha0, alpha1 in a section of the bore (Gaussian)", -0.95, 20.0, default=0.0),
    Spec("friction_bump_position", "m", "centre x_p of that section", -10.0, 10.0, default=0.0),
    Spec("friction_bump_width", "m", "full width at half height of that section", 0.0, 10.0, True, default=0.01),
    Spec("load_spring_stiffness", "N/m", "external elastic load on the rod: force -k (x_p - x0)", 0.0, 1e9, default=0.0),
    Spec("load_spring_position", "m", "piston position x0 at which the load spring is relaxed", -10.0, 10.0, default=0.0),
    Spec("leakage_turbulent_coefficient", "m^3/(s sqrt(Pa))", "turbulent leak across the piston q = c*r(p1-p2)", 0.0, 1e-3, default=0.0),
    Spec("supply_ripple_amplitude", "Pa", "pump ripple on the supply: Ps + A sin(2 pi f t + phase)", 0.0, 1e9, default=0.0),
    Spec("supply_ripple_frequency", "Hz", "pump ripple frequency f", 0.0, 1e5, default=0.0),
    Spec("supply_ripple_phase", "rad", "pump ripple phase at t = 0 of the run", -100.0, 100.0, default=0.0),
    # rig structure the thesis model leaves out (docs/design/structural_effects.md)
    Spec("line_resistance", "Pa s/m^3", "hose between valve port and chamber: p_port - p_chamber = R q (0: no hose, "
         "pressure sensors at the chambers)", 0.0, 1e14, default=0.0),
    Spec("line_volume", "m^3", "oil volume of each hose (used when line_resistance > 0)", 0.0, 1.0, True, default=1e-6),
    Spec("friction_pressure_coefficient", "N/Pa", "Coulomb friction rises with the chamber pressures: "
         "alpha0 + c (p1 + p2)", 0.0, 1e-2, default=0.0),
    Spec("load_mass", "kg", "part of mass that rides on a compliant coupling (0: rigid)", 0.0, 1e5, default=0.0),
    Spec("load_frequency", "Hz", "coupling natural frequency sqrt(k/load_mass)/(2 pi)", 0.0, 1e5, True, default=30.0),
    Spec("load_damping_ratio", "", "coupling damping ratio c/(2 sqrt(k load_mass))", 0.0, 10.0, default=0.01),
    Spec("underlap_width", "V", "spool underlap: all four edges open by this much at null", 0.0, 10.0, default=0.0),
    Spec("beta_drift_rate", "1/s", "relative change of beta per second of run time: beta (1 + r t)", -1.0, 1.0,
         default=0.0),
    Spec("alpha2_drift_rate", "1/s", "relative change of alpha2 per second of run time: alpha2 (1 + r t)", -1.0, 1.0,
         default=0.0),
    Spec("leakage_drift_rate", "m^3/(s Pa s)", "change of the laminar leak coefficient per second of run time: "
         "c + r t (floored at 0)", -1e-8, 1e-8, default=0.0),
)

ALL_SPECS = REFERENCE_SPECS + EXTENSION_SPECS
SPEC_BY_NAME = {s.name: s for s in ALL_SPECS}
PARAMETER_NAMES = tuple(s.name for s in ALL_SPECS)

# Flat array layout for the numba kernels: the specs, then derived areas.
_idx = {name: i for i, name in enumerate(PARAMETER_NAMES)}
IDX_BORE = _idx["bore_diameter"]
IDX_ROD = _idx["rod_diameter"]
IDX_L = _idx["stroke"]
IDX_M = _idx["mass"]
IDX_G = _idx["gravity"]
IDX_VD1 = _idx["dead_volume_1"]
IDX_VD2 = _idx["dead_volume_2"]
IDX_BETA = _idx["beta"]
IDX_CV = _idx["Cv"]
IDX_PS = _idx["supply_pressure"]
IDX_PT = _idx["tank_pressure"]
IDX_TAU = _idx["tau"]
IDX_TAUD = _idx["tau_d"]
IDX_UMAX = _idx["u_max"]
IDX_DP0 = _idx["dP0"]
IDX_A0 = _idx["alpha0"]
IDX_A1F = _idx["alpha1"]
IDX_A2F = _idx["alpha2"]
IDX_VS = _idx["v_s"]
IDX_S0 = _idx["sigma0"]
IDX_S1 = _idx["sigma1"]
IDX_KSTOP = _idx["k_stop"]
IDX_CSTOP = _idx["c_stop"]
IDX_LEAK = _idx["leakage_coefficient"]
IDX_DEADBAND = _idx["deadband_width"]
IDX_ASYM = _idx["asymmetry_ratio"]
IDX_DROOP = _idx["supply_droop"]
IDX_AIR = _idx["air_fraction"]
IDX_FPOS = _idx["friction_position_gradient"]
IDX_FDRIFT = _idx["friction_drift_rate"]
IDX_VDELAY = _idx["valve_delay"]
IDX_NULLBIAS = _idx["valve_null_bias"]
IDX_FDIR = _idx["friction_direction_ratio"]
IDX_BUMP_H = _idx["friction_bump_height"]
IDX_BUMP_X = _idx["friction_bump_position"]
IDX_BUMP_W = _idx["friction_bump_width"]
IDX_KSPRING = _idx["load_spring_stiffness"]
IDX_XSPRING = _idx["load_spring_position"]
IDX_LEAK_T = _idx["leakage_turbulent_coefficient"]
IDX_RIP_A = _idx["supply_ripple_amplitude"]
IDX_RIP_F = _idx["supply_ripple_frequency"]
IDX_RIP_PH = _idx["supply_ripple_phase"]
IDX_LINE_R = _idx["line_resistance"]
IDX_LINE_V = _idx["line_volume"]
IDX_FPRESS = _idx["friction_pressure_coefficient"]
IDX_LOAD_M = _idx["load_mass"]
IDX_LOAD_F = _idx["load_frequency"]
IDX_LOAD_Z = _idx["load_damping_ratio"]
IDX_UNDERLAP = _idx["underlap_width"]
IDX_BETA_DRIFT = _idx["beta_drift_rate"]
IDX_A2_DRIFT = _idx["alpha2_drift_rate"]
IDX_LEAK_DRIFT = _idx["leakage_drift_rate"]
IDX_AREA1 = len(PARAMETER_NAMES)
IDX_AREA2 = IDX_AREA1 + 1
N_PARAM_ARRAY = IDX_AREA2 + 1

DEFAULT_CONFIG_NAME = "hydraulic_ros.yaml"


def _check_value(name: str, value, source: str) -> float:
    spec = SPEC_BY_NAME[name]
    where = f" in {source}" if source else ""
    if isinstance(value, str):  # PyYAML (YAML 1.1) reads 1.816e6 as a string; ROS reads a double
        try:
            value = float(value)
        except ValueError:
            pass
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ParameterError(f"parameter '{name}'{where} is {value!r}, not a number; allowed: {spec.range_text()}")
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(f"parameter '{name}'{where} is {v}; allowed: finite, {spec.range_text()}")
    bad_low = v <= spec.low if spec.low_open else v < spec.low
    if bad_low or v > spec.high:
        raise ParameterError(f"parameter '{name}'{where} = {v:g} is out of range; allowed: {spec.range_text()}")
    return v


@dataclass(frozen=True)
class PlantParameters:
    """Every constant of the reference plant (docs/design/plant_model.md), SI units, validated."""

    values: Mapping[str, float] = field(default_factory=dict)

    # -- construction -------------------------------------------------------
    @classmethod
    def from_dict(cls, data: Mapping, source: str = "", allow_extra: bool = True) -> "PlantParameters":
        """Validate ``data`` (name -> number). Keys not in the model are ignored
        when ``allow_extra`` (a ROS file also holds controller gains)."""
        vals: dict[str, float] = {}
        for spec in ALL_SPECS:
            if spec.name in data:
                vals[spec.name] = _check_value(spec.name, data[spec.name], source)
            elif spec.default is not None:
                vals[spec.name] = spec.default
            else:
                where = f" in {source}" if source else ""
                raise ParameterError(f"missing parameter '{spec.name}'{where}; expected {spec.description}, {spec.range_text()}")
        if not allow_extra:
            extra = sorted(set(data) - set(PARAMETER_NAMES))
            if extra:
                raise ParameterError(f"unknown parameter '{extra[0]}' in {source or 'parameters'}; known: {', '.join(PARAMETER_NAMES)}")
        p = cls(vals)
        p._check_geometry(source)
        check_passivity(p)  # LuGre passivity bound: one log line, never a refusal
        return p

    @classmethod
    def default(cls) -> "PlantParameters":
        """The packaged default parameters (the default file of :func:`default_config_path`)."""
        return load_parameters(default_config_path())

    def _check_geometry(self, source: str) -> None:
        where = f" in {source}" if source else ""
        v = self.values
        if v["rod_diameter"] >= v["bore_diameter"]:
            raise ParameterError(
                f"parameter 'rod_diameter'{where} = {v['rod_diameter']:g} m must be smaller than bore_diameter = {v['bore_diameter']:g} m")
        if v["deadband_width"] > 0.0 and v["underlap_width"] > 0.0:
            raise ParameterError(f"parameters 'deadband_width' and 'underlap_width'{where} are both > 0: a spool is "
                                 "overlapped or underlapped, not both; set one of them to 0")
        if v["load_mass"] >= v["mass"]:
            raise ParameterError(f"parameter 'load_mass'{where} = {v['load_mass']:g} kg must be below mass = "
                                 f"{v['mass']:g} kg (it is the part of the moving mass on the compliant coupling)")
        if v["tank_pressure"] >= v["supply_pressure"]:
            raise ParameterError(
                f"parameter 'tank_pressure'{where} = {v['tank_pressure']:g} Pa must be below supply_pressure = {v['supply_pressure']:g} Pa")
        # chamber volumes over the stroke: V1 = Vd1 + A1*x, V2 = Vd2 + A2*(L - x);
        # the end stops let the piston pass the ends by a little; require a margin
        # of 1 % of the stroke so no chamber volume reaches zero there.
        margin = 0.01 * v["stroke"]
        if v["dead_volume_1"] - self.area_1 * margin <= 0.0:
            raise ParameterError(
                f"parameter 'dead_volume_1'{where} = {v['dead_volume_1']:g} m^3 lets chamber 1 reach zero volume near x_p = 0; "
                f"allowed: > {self.area_1 * margin:g} m^3")
        if v["dead_volume_2"] - self.area_2 * margin <= 0.0:
            raise ParameterError(
                f"parameter 'dead_volume_2'{where} = {v['dead_volume_2']:g} m^3 lets chamber 2 reach zero volume near x_p = L; "
                f"allowed: > {self.area_2 * margin:g} m^3")

    # -- access -------------------------------------------------------------
    def __getitem__(self, name: str) -> float:
        return self.values[name]

    def __getattr__(self, name: str) -> float:
        # dataclass fields are found first; this serves parameter names
        values = object.__getattribute__(self, "values")
        if name in values:
            return values[name]
        raise AttributeError(name)

    @property
    def area_1(self) -> float:
        """Cap-side piston area A1 = pi/4 bore^2 [m^2]."""
        return math.pi / 4.0 * self.values["bore_diameter"] ** 2

    @property
    def area_2(self) -> float:
        """Rod-side annulus area A2 = A1 - pi/4 rod^2 [m^2]."""
        return self.area_1 - math.pi / 4.0 * self.values["rod_diameter"] ** 2

    def replace(self, **changes: float) -> "PlantParameters":
        """A new validated set with ``changes`` applied."""
        unknown = [k for k in changes if k not in SPEC_BY_NAME]
        if unknown:
            raise ParameterError(f"unknown parameter '{unknown[0]}'; known: {', '.join(PARAMETER_NAMES)}")
        d = dict(self.values)
        d.update(changes)
        return PlantParameters.from_dict(d)

    def to_dict(self, include_extensions: bool = True) -> dict[str, float]:
        """Parameter values by name, in SI units.

        Parameters
        ----------
        include_extensions : bool, optional
            False: only the thesis' reference parameters, without the extensions of this package.

        Returns
        -------
        dict of str to float
            Values in each parameter's SI unit (see :class:`Spec`).
        """
        names = PARAMETER_NAMES if include_extensions else tuple(s.name for s in REFERENCE_SPECS)
        return {n: float(self.values[n]) for n in names}

    def to_array(self) -> np.ndarray:
        """Flat float64 array for the numba kernels (slots ``IDX_*``)."""
        a = np.empty(N_PARAM_ARRAY)
        for i, n in enumerate(PARAMETER_NAMES):
            a[i] = self.values[n]
        a[IDX_AREA1] = self.area_1
        a[IDX_AREA2] = self.area_2
        return a

    def rest_pressures(self) -> tuple[float, float]:
        """Rest state of the design page: p2 = 0.45 Ps, p1 = (p2 A2 + m g)/A1."""
        p2 = 0.45 * self.values["supply_pressure"]
        p1 = (p2 * self.area_2 + self.values["mass"] * self.values["gravity"]) / self.area_1
        return p1, p2


def default_config_path(name: str = "") -> str:
    """The package's default parameter file, or ``name`` (a path relative to ``config/``, e.g.
    ``effects/load_spring.yaml``): source tree, or share/ of a ROS install.

    Parameters
    ----------
    name : str, optional
        File relative to ``config/`` (empty: ``DEFAULT_CONFIG_NAME``).

    Returns
    -------
    str
        Path of the first candidate that exists (source tree, installed share/, package data).

    Raises
    ------
    ParameterError
        If none exists (one line naming the places looked in).
    """
    name = name or DEFAULT_CONFIG_NAME
    here = os.path.dirname(os.path.abspath(__file__))
    candidates = [os.path.join(here, "..", "..", "config", name)]
    try:  # installed ROS package
        from ament_index_python.packages import get_package_share_directory  # type: ignore

        candidates.append(os.path.join(get_package_share_directory("hydraulic_ros"), "config", name))
    except Exception:  # noqa: BLE001 - ament index absent or package not installed
        pass
    candidates.append(os.path.join(here, "..", "data", name))
    for c in candidates:
        if os.path.isfile(c):
            return os.path.normpath(c)
    raise ParameterError(f"parameter file {name} not found (looked in {', '.join(candidates)})")


def read_parameter_file(path: str) -> dict:
    """Flatten a ROS parameter file to name -> value.

    Accepts the ``NODE_OR_/**: ros__parameters: {...}`` layout (sections of all
    nodes merged, ``/**`` first) or a plain mapping of names to values.

    Parameters
    ----------
    path : str
        The YAML file.

    Returns
    -------
    dict
        Parameter name -> value as written (SI units for the plant's parameters).

    Raises
    ------
    ParameterError
        One line: the file is missing, is not valid YAML, or is not a mapping of that layout.
    """
    import yaml

    if not os.path.isfile(path):
        raise ParameterError(f"parameter file {path} does not exist")
    try:
        with open(path, encoding="utf-8") as fh:
            data = yaml.safe_load(fh)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        raise ParameterError(f"parameter file {path} does not parse as YAML{where}: {getattr(exc, 'problem', exc)}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"parameter file {path} cannot be read: {exc}") from None
    if not isinstance(data, dict):
        raise ParameterError(f"parameter file {path} holds no mapping of parameters")
    sections = [v for v in data.values() if isinstance(v, dict) and "ros__parameters" in v]
    if sections:
        flat: dict = {}
        keys = sorted(data, key=lambda k: 0 if k == "/**" else 1)
        for k in keys:
            v = data[k]
            if isinstance(v, dict) and isinstance(v.get("ros__parameters"), dict):
                flat.update(_flatten(v["ros__parameters"]))
        return flat
    return _flatten(data)


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def load_parameters(path: str | None = None) -> PlantParameters:
    """Load and validate the plant parameters of a ROS parameter file
    (``None``: the package default).

    Parameters
    ----------
    path : str, optional
        ROS parameter file (None: :func:`default_config_path`).

    Returns
    -------
    PlantParameters
        The validated parameters (SI units).

    Raises
    ------
    ParameterError
        One line naming the file and the parameter that is missing, unknown or out of range.
    """
    path = path or default_config_path()
    return PlantParameters.from_dict(read_parameter_file(path), source=path)


def yaml_float(v: float) -> str:
    """A float as YAML reads it back as a float, in YAML 1.1 (PyYAML) as in 1.2 (ROS): the shortest
    round-trip digits with a decimal point in the mantissa and a signed exponent (``1.0e-12``,
    ``1.816e+06``; PyYAML reads ``1e-12`` and ``1.816e6`` as strings).

    Parameters
    ----------
    v : float
        The value (any unit).

    Returns
    -------
    str
        Its YAML text (``.nan``, ``.inf``, ``-.inf`` for non-finite values).
    """
    v = float(v)
    if not math.isfinite(v):
        return ".nan" if math.isnan(v) else (".inf" if v > 0 else "-.inf")
    s = repr(v)
    if "e" in s or "E" in s:
        mant, exp = s.lower().split("e")
        if "." not in mant:
            mant += ".0"
        sign = "-" if exp.startswith("-") else "+"
        return f"{mant}e{sign}{exp.lstrip('+-').zfill(2)}"
    return s if "." in s else s + ".0"


def write_parameter_file(path: str, values: Mapping[str, float], node: str = "/**", comments: Mapping[str, str] | None = None,
                         header: str = "") -> None:
    """Write ``values`` as a ROS parameter file the nodes load with ``--params-file`` (floats via
    :func:`yaml_float`; ``header``: comment lines at the top).

    Parameters
    ----------
    path : str
        File to write.
    values : mapping of str to float
        Parameter name -> value (SI units; bools and strings are written as such).
    node : str, optional
        Node section, ``/**``: every node.
    comments : mapping of str to str, optional
        Parameter name -> end-of-line comment.
    header : str, optional
        Comment lines at the top.
    """
    comments = comments or {}
    lines = [f"# {h}" if h else "#" for h in header.splitlines()] + [f"{node}:", "  ros__parameters:"]
    for k, v in values.items():
        if isinstance(v, (bool, np.bool_)):
            val = "true" if v else "false"
        elif isinstance(v, (float, np.floating)):
            val = yaml_float(v)
        else:
            val = f'"{v}"' if isinstance(v, str) else repr(int(v) if isinstance(v, np.integer) else v)
        c = f"  # {comments[k]}" if k in comments else ""
        lines.append(f"    {k}: {val}{c}")
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")
    os.replace(tmp, path)
