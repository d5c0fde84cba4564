"""Effect module interface: a model extension (plant parameters or sensor artefacts) with its
fitted parameters, the subsystems it shows in, its signature and its separating test."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from ..fitting import Param


@dataclass(frozen=True)
class Variant:
    """One form of an effect (e.g. a laminar or a turbulent leak, the p1 or the p2 sensor).
    ``params``: the fitted :class:`Param` list, the main parameter first; ``fixed``: targets set
    for this form ((target, value) pairs, e.g. ("art:position_lag_order", 2)); ``report``: what
    the report says about the form ((key, value) pairs, e.g. ("channel", "p1")); ``rank``: a form of
    higher rank (more elaborate: a second-order lag, a localised bump) replaces one of lower rank only
    when it fits clearly better."""

    label: str
    params: tuple
    fixed: tuple = ()
    report: tuple = ()
    rank: int = 0  # preference among the forms: a higher rank is named only when clearly better


@dataclass(frozen=True)
class Effect:
    """One catalogue effect.

    ``kind`` "sensor", "valve" or "plant"; ``subsystems`` the balances it changes ("valve",
    "hydraulic", "force"); ``variants`` its forms; ``signature`` the residual pattern it leaves;
    ``separating_test`` the experiment that tells it from its ``lookalikes``; ``guess`` (optional)
    ``guess(diagnosis, variant) -> [start values]`` for parameters a grid cannot seed (a frequency,
    a position along the stroke); ``fit_subsystems`` the balances the fit uses when not all of
    ``subsystems`` carry clean evidence (the others are still evaluated on held-out data);
    ``periodic``: the effect changes the residuals by a line (a pump ripple) rather than by slow
    structure, so its effect size is judged per sample (50-sample block means, the slow-structure
    statistic, average a line at f away by sinc(f BLOCK dt): 0.64 at 10 Hz, 0 at 20 Hz); ``limit``
    (optional) ``limit(diagnosis) -> dict``: the smallest size of the effect the recording could show
    (reported under ``detection_limits``, so that a ``none`` says what it cannot rule out)."""

    name: str
    kind: str
    subsystems: tuple
    variants: tuple
    signature: str
    separating_test: str
    meaning: str = ""
    lookalikes: tuple = ()
    guess: Callable | None = None
    fit_subsystems: tuple = ()  # balances the parameters are fitted on (default: all in ``subsystems``)
    periodic: bool = False  # a line in the residuals, not slow structure (effect size per sample)
    limit: Callable | None = None  # limit(diagnosis) -> dict: the smallest effect the recording could show

    @property
    def main(self) -> str:
        return self.variants[0].params[0].name


def single(name, target, unit, low, high, scale, grid, **kw) -> tuple:
    """The one-variant, one-parameter form most effects have."""
    return (Variant("", (Param(name, target, unit, low, high, scale, grid=tuple(grid), **kw),)),)
