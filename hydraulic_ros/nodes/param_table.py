"""One declarative parameter table per node: declare, validate and apply every ROS parameter from it.

In the style of :mod:`hydraulic_ros.model.parameters` (a ``Spec`` per constant):
each :class:`Param` names a parameter, its type, default, unit and allowed
range, whether it is read-only, and which *group* of the node has to be rebuilt
when it changes (``rebuild``). The node gives one builder per group (values ->
the object that depends on them, raising on a bad combination) and one
``apply`` that swaps the new objects in; the table does the rest:

* **declare** every entry with a descriptor (description, unit, range,
  read-only) and check the start-up values (params files, ``-p``): a bad one
  ends the node with one line naming the parameter and the range
  (:class:`~hydraulic_ros.exceptions.NodeStartupError`);
* **validate** every set request: type, range, choices, then the builders of
  the touched groups on the candidate values (e.g. ``rod_diameter`` >=
  ``bore_diameter``, ``lambda1 <= 0``): one failure refuses the whole request
  with the reason, the old values and objects stay;
* **apply** an accepted request: the touched groups are rebuilt from the new
  values and handed to the node's ``apply`` (same thread as the callbacks, so
  the next cycle uses them).

A double parameter accepts an integer (``ros2 param set NODE eps 2``, ``-p
eps:=2``) and a string that spells a number (``ros2 param load`` sends 2e-05 as
the string '2e-05', see :meth:`Binding.pre_set`): converted before rclpy's type
check. ``ros2 param load`` sets
one parameter per request; ``hydraulic-param load --atomic`` sends a file as one
request, so a file whose combination fails validation is refused as a whole.

Adding a parameter to a node is one line in its table::

    Param("stale_timeout_periods", int, 10, "periods without a complete sample before 0 V", low=1, high=100000)
    Param("eta", float, 1.0e4, "reaching gain (eq. 6.31)", "m/s^3", low=0.0, low_open=True, rebuild="gains")

An entry without ``rebuild`` is a plain value the node reads from
``binding.values`` (or copies in ``apply``); with ``rebuild="gains"`` the
node's ``gains`` builder runs on every accepted change of it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Iterable, Mapping

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult

from ..exceptions import HydraulicRosError, NodeStartupError

_TYPE_NAMES = {float: "a floating-point number", int: "an integer", bool: "true or false", str: "a string"}


def _number(value) -> float | None:
    """``value`` as a finite float if it is an integer or a string that spells one, else None."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int):
        return float(value)
    if isinstance(value, str):
        try:
            v = float(value)
        except ValueError:
            return None
        return v if math.isfinite(v) else None
    return None


@dataclass(frozen=True)
class Param:
    """One ROS parameter of a node.

    ``type``: float, int, bool or str. ``default``: None takes the default the node passes to
    :meth:`ParamTable.declare` (plant constants come from ``config/hydraulic_ros.yaml``).
    ``low``/``high``: closed range (``low_open``: value must be > low). ``choices``: allowed
    strings. ``read_only``: fixed for the node's life. ``rebuild``: the group rebuilt when it
    changes (None: a plain value). ``unconfigured_only``: lifecycle nodes, read at ``configure``:
    writable only while unconfigured.
    """

    name: str
    type: type
    default: object
    description: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    choices: tuple = ()
    read_only: bool = False
    rebuild: str | None = None
    unconfigured_only: bool = False

    def range_text(self) -> str:
        """Allowed values as text for error messages, e.g. ``"> 0 and <= 1000 Hz"`` or ``"one of a, b"``."""
        if self.choices:
            return "one of " + ", ".join(self.choices)
        if self.low is None and self.high is None:
            return _TYPE_NAMES[self.type]
        lo = "" if self.low is None else (f"> {self.low:g}" if self.low_open else f">= {self.low:g}")
        hi = "" if self.high is None or math.isinf(self.high) else f"<= {self.high:g}"
        unit = f" {self.unit}" if self.unit else ""
        return " and ".join(x for x in (lo, hi) if x) + unit

    def check(self, value):
        """``(value converted to the entry's type, None)`` or ``(None, reason)``."""
        t = self.type
        if t is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                return None, f"expected a number, got {value!r}"
            value = float(value)
            if not math.isfinite(value):
                return None, f"must be finite, got {value!r}"
        elif t is int:
            if isinstance(value, bool) or not isinstance(value, int):
                return None, f"expected an integer, got {value!r}"
        elif t is bool:
            if not isinstance(value, bool):
                return None, f"expected true or false, got {value!r}"
        elif not isinstance(value, str):
            return None, f"expected a string, got {value!r}"
        if self.choices and value not in self.choices:
            return None, f"'{value}' unknown; allowed: {', '.join(self.choices)}"
        if t in (float, int):
            bad_low = self.low is not None and (value <= self.low if self.low_open else value < self.low)
            if bad_low or (self.high is not None and value > self.high):
                return None, f"{value:g} is out of range; allowed: {self.range_text()}"
        return value, None

    def descriptor(self) -> ParameterDescriptor:
        """The ROS descriptor (what ``ros2 param describe`` prints): description with the unit, the
        range, read-only. An open lower bound (``low_open``) is expressed exactly: the range starts at
        the next double above ``low`` (``ros2 param describe`` shows e.g. "Min value: 5e-324" for > 0,
        and rclpy itself refuses ``low``), and the constraints text says "> low"."""
        unit = f" [{self.unit}]" if self.unit else ""
        d = ParameterDescriptor(description=f"{self.description}{unit}", read_only=self.read_only)
        if self.choices:
            d.additional_constraints = "one of: " + ", ".join(self.choices)
        elif self.low is not None or self.high is not None:
            d.additional_constraints = f"allowed: {self.range_text()}"
        if self.type is float and (self.low is not None or self.high is not None):
            lo = -math.inf if self.low is None else float(self.low)
            lo = math.nextafter(lo, math.inf) if self.low_open and self.low is not None else lo
            hi = math.inf if self.high is None else float(self.high)
            d.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]
        elif self.type is int and (self.low is not None or self.high is not None):
            lo = -2**63 if self.low is None else int(self.low) + (1 if self.low_open else 0)
            hi = 2**63 - 1 if self.high is None else int(self.high)
            d.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=0)]
        return d


@dataclass
class Binding:
    """A table attached to one node: ``values`` (name -> current value) and ``built`` (group ->
    current object), both kept up to date on every accepted change."""

    table: "ParamTable"
    node: object
    values: dict
    built: dict
    builders: Mapping[str, Callable[[dict], object]]
    apply: Callable[[dict, dict], None]
    writable: Callable[[Param], str | None] | None = None
    log_changes: bool = True

    # --- rclpy callbacks -------------------------------------------------------------
    def pre_set(self, params):
        """Integers for double parameters become doubles, before rclpy's type check; so do strings
        that spell a finite number (``ros2 param load`` passes every value through ``str()`` and YAML
        again: 2e-05, written 2.0e-5 in the file, comes back as the string '2e-05')."""
        from rclpy.parameter import Parameter

        out = []
        for p in params:
            e = self.table.get(p.name)
            if e is not None and e.type is float and p.type_ in (Parameter.Type.INTEGER, Parameter.Type.STRING):
                v = _number(p.value)
                if v is not None:
                    p = Parameter(p.name, Parameter.Type.DOUBLE, v)
            out.append(p)
        return out

    def _changes(self, params) -> tuple[dict, str | None]:
        changes = {}
        for p in params:
            e = self.table.get(p.name)
            if e is None:
                continue  # not ours (use_sim_time ...)
            value, reason = e.check(p.value)
            if reason is None and self.writable is not None and value != self.values.get(p.name):
                reason = self.writable(e)  # an unchanged value is fine in any state
            if reason:
                return {}, f"{p.name}: {reason}"
            changes[p.name] = value
        return changes, None

    def _build(self, changes: dict) -> tuple[dict, dict]:
        candidate = {**self.values, **changes}
        groups = {self.table[n].rebuild for n in changes} - {None}
        return candidate, {g: self.builders[g](candidate) for g in sorted(groups)}

    def on_set(self, params) -> SetParametersResult:
        """Check parameter callback: refuse a change that fails its range or its builder.

        Parameters
        ----------
        params : list of rclpy.parameter.Parameter
            The parameters being set.

        Returns
        -------
        rcl_interfaces.msg.SetParametersResult
            Successful, or not with a one-line reason naming the parameter.
        """
        changes, reason = self._changes(params)
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        try:
            self._build(changes)
        except (HydraulicRosError, ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc).splitlines()[0])
        return SetParametersResult(successful=True)

    def post_set(self, params) -> None:
        """Apply callback: store accepted changes, rebuild their groups, hand them to ``apply`` and log them.

        Parameters
        ----------
        params : list of rclpy.parameter.Parameter
            The parameters that were set.
        """
        changes, _ = self._changes(params)
        if not changes:
            return
        candidate, built = self._build(changes)
        self.values.update(changes)
        self.built.update(built)
        self.apply(changes, built)
        if self.log_changes:
            log = self.node.get_logger()
            for k, v in changes.items():
                log.info(f"{k} set to {v!r}")


class ParamTable:
    """The ordered parameter table of a node (see the module docstring)."""

    def __init__(self, *entries: Param | Iterable[Param]):
        flat: list[Param] = []
        for e in entries:
            flat.extend([e] if isinstance(e, Param) else list(e))
        self.entries = tuple(flat)
        self._by_name = {e.name: e for e in self.entries}
        if len(self._by_name) != len(self.entries):
            raise ValueError("duplicate parameter name in table")

    def __iter__(self):
        return iter(self.entries)

    def __getitem__(self, name: str) -> Param:
        return self._by_name[name]

    def __contains__(self, name: str) -> bool:
        return name in self._by_name

    def get(self, name: str) -> Param | None:
        """The table entry named ``name``, or None."""
        return self._by_name.get(name)

    def names(self, *, writable: bool | None = None, rebuild: str | None = None) -> tuple[str, ...]:
        """Names of the entries, in table order.

        Parameters
        ----------
        writable : bool, optional
            True: only writable entries; False: only read-only ones; None: all.
        rebuild : str, optional
            Only entries that rebuild this group (None: any).

        Returns
        -------
        tuple of str
            The parameter names.
        """
        return tuple(e.name for e in self.entries
                     if (writable is None or writable != e.read_only) and (rebuild is None or e.rebuild == rebuild))

    def defaults(self, defaults: Mapping | None = None) -> dict:
        """name -> default (``defaults`` fill the entries whose default is None)."""
        out = {}
        for e in self.entries:
            d = e.default if e.default is not None else (defaults or {}).get(e.name)
            if d is None:
                raise NodeStartupError(f"parameter {e.name}: no default value")
            out[e.name] = float(d) if e.type is float else d
        return out

    # --- start-up -------------------------------------------------------------------
    def declare(self, node, defaults: Mapping | None = None) -> dict:
        """Declare every entry on ``node``; the start-up values (after params files and ``-p``),
        checked. Raises NodeStartupError (one line) for a bad value."""
        from rclpy.exceptions import InvalidParameterTypeException, ParameterException

        values = {}
        for name, default in self.defaults(defaults).items():
            e = self._by_name[name]
            try:
                try:
                    value = node.declare_parameter(name, default, e.descriptor()).value
                except InvalidParameterTypeException:
                    override = getattr(node, "_parameter_overrides", {}).get(name)
                    as_float = _number(override.value) if e.type is float and override is not None else None
                    if as_float is None:
                        raise
                    # an integer or a number-string for a double parameter (-p eps:=2): the double it means
                    value = node.declare_parameter(name, as_float, e.descriptor(), ignore_override=True).value
            except ParameterException as exc:
                override = getattr(node, "_parameter_overrides", {}).get(name)
                got = f", got {override.value!r}" if override is not None else ""
                raise NodeStartupError(f"parameter {name}: allowed {e.range_text()}{got} ({type(exc).__name__})") from None
            value, reason = e.check(value)
            if reason:
                raise NodeStartupError(f"parameter {name}: {reason}")
            values[name] = value
        return values

    def bind(self, node, builders: Mapping[str, Callable[[dict], object]], apply: Callable[[dict, dict], None],
             defaults: Mapping | None = None, writable: Callable[[Param], str | None] | None = None) -> Binding:
        """Declare (:meth:`declare`), build every group once from the start-up values (a failing builder
        ends the node with its one-line reason) and attach the set-parameter callbacks. ``apply(changes,
        built)`` gets the accepted ``name -> value`` changes and the rebuilt ``group -> object``."""
        missing = {e.rebuild for e in self.entries} - {None} - set(builders)
        if missing:
            raise ValueError(f"no builder for group(s) {', '.join(sorted(missing))}")
        values = self.declare(node, defaults)
        built = {}
        for g, build in builders.items():
            try:
                built[g] = build(values)
            except (HydraulicRosError, ValueError, TypeError) as exc:
                raise NodeStartupError(str(exc).splitlines()[0]) from None
        b = Binding(self, node, values, built, builders, apply, writable)
        node.add_pre_set_parameters_callback(b.pre_set)
        node.add_on_set_parameters_callback(b.on_set)
        node.add_post_set_parameters_callback(b.post_set)
        return b


def plant_model_params(rebuild: str = "model") -> tuple[Param, ...]:
    """The plant constants of :mod:`hydraulic_ros.model.parameters` (reference and extension specs) as
    table entries; defaults from the package's ``config/hydraulic_ros.yaml`` (pass
    :func:`plant_defaults` to :meth:`ParamTable.declare`).

    Parameters
    ----------
    rebuild : str, optional
        Builder group of the entries.

    Returns
    -------
    tuple of Param
        One entry per plant parameter (SI units, ranges of its ``Spec``).
    """
    from ..model.parameters import ALL_SPECS

    return tuple(Param(s.name, float, s.default, s.description, s.unit, low=s.low,
                       high=s.high if math.isfinite(s.high) else None, low_open=s.low_open, rebuild=rebuild)
                 for s in ALL_SPECS)


def plant_defaults() -> dict:
    """The package's plant parameters (``config/hydraulic_ros.yaml``) as name -> value."""
    from ..model.parameters import ParameterError, load_parameters

    try:
        return load_parameters().to_dict()
    except ParameterError as exc:
        raise NodeStartupError(str(exc)) from None


def build_plant_parameters(values: Mapping):
    """The validated :class:`~hydraulic_ros.model.parameters.PlantParameters` of a node's values.

    Parameters
    ----------
    values : mapping
        Parameter values by name (SI units).

    Returns
    -------
    PlantParameters
        The plant model.

    Raises
    ------
    ParameterError
        If the values are not a valid plant.
    """
    from ..model.parameters import PARAMETER_NAMES, PlantParameters

    return PlantParameters.from_dict({k: values[k] for k in PARAMETER_NAMES}, source="ROS parameters")


def sensor_params(names: Iterable[str] | None = None, rebuild: str = "sensor") -> tuple[Param, ...]:
    """The sensor-chain parameters of :data:`hydraulic_ros.model.sensors.SENSOR_PARAMETERS` (all, or
    ``names``) as table entries, neutral defaults.

    Parameters
    ----------
    names : iterable of str, optional
        Which parameters (None: all).
    rebuild : str, optional
        Builder group of the entries.

    Returns
    -------
    tuple of Param
        The entries (SI units).
    """
    from ..model.sensors import SENSOR_PARAMETERS

    out = []
    for name, (_, unit, description, lo, hi, neutral) in SENSOR_PARAMETERS.items():
        if names is None or name in names:
            kind = int if isinstance(neutral, int) else float
            out.append(Param(name, kind, neutral, description, unit, low=lo, high=hi, rebuild=rebuild))
    return tuple(out)


def build_sensor_artefacts(values: Mapping):
    """The :class:`~hydraulic_ros.model.sensors.SensorArtefacts` of a node's values.

    Parameters
    ----------
    values : mapping
        Parameter values by name (offsets [Pa], gains [1], lag [s], quadratic [1/m], centre [m]).

    Returns
    -------
    SensorArtefacts
        The artefacts.
    """
    from ..model.sensors import SensorArtefacts

    return SensorArtefacts.from_parameters(values)
