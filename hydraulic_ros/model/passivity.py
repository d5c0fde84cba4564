"""Passivity of the LuGre friction model (eq. 5.5-5.7) and the energy it dissipates.

With g(v) = alpha0 + alpha1 exp(-(v/v_s)^2) between F_c = alpha0 and F_s = alpha0 + alpha1, the
map v -> F_f of the LuGre model is passive (a seal that cannot deliver energy) only if the bristle
damping satisfies

    sigma1 <= alpha2 F_c / (F_s - F_c) = alpha2 alpha0 / alpha1                    (PASSIVITY BOUND)

(Barabanov and Ortega, "Necessary and sufficient conditions for passivity of the LuGre friction
model", IEEE Trans. Automatic Control 45(4):830-832, 2000; the bound is also discussed with the
stick-slip it causes in Astrom and Canudas de Wit, "Revisiting the LuGre friction model", IEEE
Control Systems Magazine 28(6):101-114, 2008). The derivation with the bristle storage
sigma0 z^2/2: substituting eq. 5.5 into F_f v gives::

    F_f v - d/dt(sigma0 z^2/2) = sigma0^2 |v| z^2 / g + alpha2 v^2 + sigma1 v^2 (1 - sigma0 z sgn(v) / g)

The last term is negative where the bristles are deflected beyond their steady state
(``sigma0 |z| > g(v)``, which happens when g drops along the Stribeck curve). With ``|z| <= F_s/sigma0``
its worst case, at ``|v| -> oo`` with ``sigma0 |z| = F_s``, is v^2 (alpha2 - sigma1 (F_s - F_c)/F_c): the
dissipation rate stays >= 0 for every motion exactly when the bound holds. The thesis' sigma1
(1.64e3 .. 8e5 N s/m against a bound of 445 N s/m with table 5.1) is far outside: its friction
can release energy, which drives violent stick-slip.

:func:`check_passivity` (called by parameter validation) logs one warning line on the logger
``hydraulic_ros.model.passivity`` (silent unless the application configures logging, so that
command-line tools keep their one-line errors). :func:`~hydraulic_ros.model.plant.friction_power` is the dissipation rate
above; the integrator accumulates it (``integrator.friction_dissipation``): a run in which it goes
negative has seen the friction release energy.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

LOG = logging.getLogger(__name__)
LOG.addHandler(logging.NullHandler())
_warned: set[tuple[float, float, float, float]] = set()


@dataclass(frozen=True)
class PassivityCheck:
    """``sigma1`` against the bound ``alpha2 alpha0 / alpha1`` [N s/m]."""

    sigma1: float
    bound: float

    @property
    def passive(self) -> bool:
        """True when ``sigma1`` [N s/m] is within the passivity bound [N s/m]."""
        return self.sigma1 <= self.bound

    @property
    def ratio(self) -> float:
        """sigma1 / bound (> 1: outside the passivity region)."""
        return self.sigma1 / self.bound if self.bound > 0 else float("inf")

    def message(self) -> str:
        """One-line verdict naming sigma1 and the bound [N s/m] (and the ratio when outside)."""
        if self.passive:
            return f"sigma1 = {self.sigma1:g} N s/m is within the LuGre passivity bound alpha2 alpha0/alpha1 = {self.bound:.4g} N s/m"
        return (f"sigma1 = {self.sigma1:g} N s/m is {self.ratio:.3g}x the LuGre passivity bound alpha2 alpha0/alpha1 = "
                f"{self.bound:.4g} N s/m (Barabanov and Ortega 2000): the friction model can release energy (stick-slip)")


def passivity_bound(alpha0: float, alpha1: float, alpha2: float) -> float:
    """Largest passive bristle damping alpha2 alpha0 / alpha1 [N s/m] (inf without a Stribeck drop).

    Parameters
    ----------
    alpha0, alpha1 : float
        Coulomb and Stribeck friction levels [N].
    alpha2 : float
        Viscous friction coefficient [N s/m].

    Returns
    -------
    float
        The bound [N s/m].
    """
    if alpha1 <= 0.0:
        return float("inf")
    return alpha2 * alpha0 / alpha1


def passivity(params) -> PassivityCheck:
    """The passivity check of a parameter set (anything indexable by parameter name).

    Parameters
    ----------
    params : mapping
        ``sigma1`` [N s/m], ``alpha0``, ``alpha1`` [N], ``alpha2`` [N s/m].

    Returns
    -------
    PassivityCheck
        sigma1 against the bound.
    """
    return PassivityCheck(float(params["sigma1"]), passivity_bound(params["alpha0"], params["alpha1"], params["alpha2"]))


def check_passivity(params) -> PassivityCheck:
    """Warn (one log line, once per distinct friction set) when ``params`` leave the passivity region.

    Parameters
    ----------
    params : mapping
        ``sigma1`` [N s/m], ``alpha0``, ``alpha1`` [N], ``alpha2`` [N s/m].

    Returns
    -------
    PassivityCheck
        sigma1 against the bound.
    """
    c = passivity(params)
    if not c.passive:
        key = (float(params["alpha0"]), float(params["alpha1"]), float(params["alpha2"]), c.sigma1)
        if key not in _warned:
            _warned.add(key)
            LOG.warning("%s", c.message())
    return c
