"""The effect plugin: everything about one catalogue effect in one object (after PySINDy's
``feature_library/base.py``: one base, explicit registration in :mod:`.` ``REGISTERED``).

An :class:`Effect` declares

- **its physics' parameters**: the forms (:class:`Variant`), each a list of fitted
  :class:`~..fitting.Param` whose ``target`` names a plant parameter (``plant:NAME``, a
  :mod:`hydraulic_ros.model.parameters` extension spec), a sensor artefact (``art:FIELD``,
  :mod:`hydraulic_ros.model.sensors`) or an added mass (``payload``);
- **its plant injection** (:meth:`Effect.inject`): the true-plant and sensor-chain parameter
  values that carry the effect at a given size, used by the generator (:mod:`..generator`) and by
  plant_sim (``config/effects/NAME.yaml`` is rendered from :attr:`Effect.example`,
  :func:`..effects.render_config`);
- **its signature** (``signature``, ``subsystems``), **look-alikes** and the **separating test**;
- **its compensation hook** (``compensation``: which smc_controller parameters carry it, or
  ``not_compensated``: why the controller cannot, logged by the controller when its model has it).

The equations themselves live in :mod:`hydraulic_ros.model.plant` (numba; the balances and the
simulator call the same functions); docs/developer/add_an_effect.md says how to add one.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from ..fitting import Param


@dataclass(frozen=True)
class Variant:
    """One form of an effect (e.g. a laminar or a turbulent leak, the p1 or the p2 sensor).

    Attributes
    ----------
    label : str
        The form's name in reports (``""`` for the only form).
    params : tuple of Param
        The fitted parameters, the main one first.
    fixed : tuple
        ``(target, value)`` pairs set for this form (e.g. ``("art:position_lag_order", 2)``).
    report : tuple
        ``(key, value)`` pairs the report says about the form (e.g. ``("channel", "p1")``).
    rank : int
        Preference among the forms: a form of higher rank (more elaborate: a second-order lag, a
        localised bump) replaces one of lower rank only when it fits clearly better.
    """

    label: str
    params: tuple
    fixed: tuple = ()
    report: tuple = ()
    rank: int = 0


def parameter_name(target: str) -> str:
    """The parameter-file name of a :class:`~..fitting.Param` target: ``plant:NAME`` -> ``NAME``,
    ``art:FIELD`` -> the :data:`~hydraulic_ros.model.sensors.SENSOR_PARAMETERS` name, ``payload`` -> ``mass``."""
    from ...model.sensors import SENSOR_PARAMETERS

    kind, _, key = target.partition(":")
    if kind == "plant":
        return key
    if kind == "art":
        return next(n for n, spec in SENSOR_PARAMETERS.items() if spec[0] == key)
    if kind == "payload":
        return "mass"
    raise ValueError(f"unknown parameter target {target!r}")


@dataclass(frozen=True)
class Effect:
    """One catalogue effect (module docstring).

    Attributes
    ----------
    name : str
        The design page's effect name.
    kind : str
        ``sensor``, ``valve`` or ``plant``: in a tie the diagnosis prefers sensor artefacts.
    subsystems : tuple of str
        The balances it changes (``valve``, ``hydraulic``, ``force``).
    variants : tuple of Variant
        Its forms.
    signature : str
        The residual pattern it leaves.
    separating_test : str
        The experiment that tells it from its ``lookalikes``.
    meaning : str
        One line of what it is.
    lookalikes : tuple of str
        Effects that leave a similar residual.
    guess : callable, optional
        ``guess(evaluator, variant) -> [start values]`` for parameters a grid cannot seed (a
        frequency, a position along the stroke).
    fit_subsystems : tuple of str
        The balances the fit uses when not all of ``subsystems`` carry clean evidence (the others
        are still evaluated on held-out data).
    periodic : bool
        The effect changes the residuals by a line (a pump ripple) rather than by slow structure: its
        effect size is judged per sample.
    limit : callable, optional
        ``limit(evaluator) -> dict``: the smallest size of the effect the recording could show
        (reported under ``detection_limits``, so that a ``none`` says what it cannot rule out).
    example : object
        A size of the effect that shows in a recording (its source in ``example_source``): what
        ``config/effects/NAME.yaml`` hides in plant_sim and what the completeness test injects.
    injection : callable, optional
        ``injection(value, base) -> {parameter: value}`` for a size given in another form than the
        main parameter (a tuple, a channel); default: ``{main parameter: value}``.
    compensation : str
        How smc_controller compensates it (``""``: it does not).
    compensating_parameters : tuple of str
        The controller parameters that carry the compensation (declared by smc_controller).
    not_compensated : str
        Why the controller cannot compensate it (when ``compensation`` is empty).
    evidence_channels : tuple of str
        The channels that carry the effect's own signature: a candidate is evidence only when its
        first-fold held-out gain summed over them is significant by itself (half of
        :data:`~..thresholds.SIGNIFICANT_GAIN`, one fold), whatever it gains elsewhere (default: no
        such channel).
    """

    name: str
    kind: str
    subsystems: tuple
    variants: tuple
    signature: str
    separating_test: str
    meaning: str = ""
    lookalikes: tuple = ()
    guess: Callable | None = None
    fit_subsystems: tuple = ()
    periodic: bool = False
    limit: Callable | None = None
    example: object = None
    example_source: str = ""
    injection: Callable | None = None
    compensation: str = ""
    compensating_parameters: tuple = ()
    evidence_channels: tuple = ()
    not_compensated: str = ""

    @property
    def main(self) -> str:
        """Name of the main parameter of the first form."""
        return self.variants[0].params[0].name

    @property
    def parameters(self) -> tuple:
        """Every parameter-file name the effect's forms fit or fix (plant, sensor or ``mass``)."""
        names = []
        for v in self.variants:
            for t in [p.target for p in v.params] + [t for t, _ in v.fixed]:
                n = parameter_name(t)
                if n not in names:
                    names.append(n)
        return tuple(names)

    def inject(self, value, base) -> dict:
        """The true-plant and sensor-chain parameters that carry the effect at size ``value``.

        Parameters
        ----------
        value : float or tuple or dict
            The effect's size: its main parameter in its unit, or the form the effect's
            ``injection`` takes (its module docstring says which).
        base : PlantParameters
            The plant the effect is added to (a payload adds to its ``mass``).

        Returns
        -------
        dict
            Parameter-file names (PlantParameters or sensor-chain names) -> value.
        """
        if self.injection is not None:
            return dict(self.injection(value, base))
        target = self.variants[0].params[0].target
        if target == "payload":
            return {"mass": float(base["mass"]) + float(value)}
        return {parameter_name(target): float(value)}


def single(name, target, unit, low, high, scale, grid, **kw) -> tuple:
    """The one-variant, one-parameter form most effects have."""
    return (Variant("", (Param(name, target, unit, low, high, scale, grid=tuple(grid), **kw),)),)
