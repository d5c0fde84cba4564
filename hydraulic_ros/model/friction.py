"""Friction models behind one interface (thesis chapter IV and V).

Each model gives the friction force for a velocity history
(:meth:`FrictionModel.force`, sampled at a fixed step, internal state carried
through) and its steady-state map (:meth:`FrictionModel.steady_state`).

- :class:`LuGre` (default), eq. 4.15-4.17 / 5.5-5.7
- :class:`ClassicalStatic` stiction + Coulomb + viscous, eq. 4.6
- :class:`StribeckMap` the static map eq. 5.12 (the LuGre steady state)
- :class:`Dahl` eq. 4.10 with F = sigma*z

The bristle state of the dynamic models is advanced by an exponential update
that is exact for a velocity held over the step, so it is stable for any
``sigma0`` and step (the stiffness notes of docs/design/plant_model.md).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy")
def stribeck_g(v, alpha0, alpha1, v_s):
    """Stribeck function g(v) = alpha0 + alpha1 exp(-(v/v_s)^2), eq. 4.16 / 5.6 [N].

    Parameters
    ----------
    v : float or numpy.ndarray
        Piston velocity [m/s].
    alpha0, alpha1 : float
        Coulomb and Stribeck friction levels [N].
    v_s : float
        Stribeck velocity [m/s].

    Returns
    -------
    float or numpy.ndarray
        g(v) [N].
    """
    r = v / v_s
    return alpha0 + alpha1 * np.exp(-r * r)


@njit(cache=True, error_model="numpy")
def stribeck_map(v, alpha0, alpha1, alpha2, v_s):
    """Steady-state LuGre friction eq. 5.12: g(v) sgn(v) + alpha2 v [N] (0 at v = 0).

    Parameters
    ----------
    v : float
        Piston velocity [m/s].
    alpha0, alpha1 : float
        Coulomb and Stribeck friction levels [N].
    alpha2 : float
        Viscous friction coefficient [N s/m].
    v_s : float
        Stribeck velocity [m/s].

    Returns
    -------
    float
        Steady-state friction force [N].
    """
    s = 0.0
    if v > 0.0:
        s = 1.0
    elif v < 0.0:
        s = -1.0
    return stribeck_g(v, alpha0, alpha1, v_s) * s + alpha2 * v


@njit(cache=True, error_model="numpy")
def lugre_z_step(z, v, dt, sigma0, g):
    """Advance the bristle state z over dt with v held (eq. 5.5), exactly:
    ``z' = v - a z`` with ``a = sigma0 |v| / g``, so ``z(dt) = z_ss + (z - z_ss) e^{-a dt}``.

    Parameters
    ----------
    z : float
        Bristle deflection at the start [m].
    v : float
        Piston velocity, held over the step [m/s].
    dt : float
        Step length [s].
    sigma0 : float
        Bristle stiffness [N/m].
    g : float
        Stribeck function g(v) [N] (:func:`stribeck_g`).

    Returns
    -------
    float
        Bristle deflection after ``dt`` [m].
    """
    a = sigma0 * abs(v) / g
    if a * dt < 1e-12:
        return z + v * dt
    z_ss = v / a
    return z_ss + (z - z_ss) * np.exp(-a * dt)


@njit(cache=True, error_model="numpy")
def lugre_force(z, v, sigma0, sigma1, alpha2, g):
    """LuGre force eq. 5.7: sigma0 z + sigma1 z' + alpha2 v, with z' from eq. 5.5.
    Returns (force [N], z' [m/s]).

    Parameters
    ----------
    z : float
        Bristle deflection [m].
    v : float
        Piston velocity [m/s].
    sigma0 : float
        Bristle stiffness [N/m].
    sigma1 : float
        Bristle damping [N s/m].
    alpha2 : float
        Viscous friction coefficient [N s/m].
    g : float
        Stribeck function g(v) [N].

    Returns
    -------
    tuple of float
        (friction force [N], z' [m/s]).
    """
    zdot = v - sigma0 * abs(v) * z / g
    return sigma0 * z + sigma1 * zdot + alpha2 * v, zdot


@njit(cache=True, error_model="numpy")
def _lugre_history(v, dt, z0, alpha0, alpha1, alpha2, v_s, sigma0, sigma1):
    n = v.shape[0]
    f = np.empty(n)
    zs = np.empty(n)
    z = z0
    for k in range(n):
        g = stribeck_g(v[k], alpha0, alpha1, v_s)
        f[k], _ = lugre_force(z, v[k], sigma0, sigma1, alpha2, g)
        zs[k] = z
        z = lugre_z_step(z, v[k], dt, sigma0, g)
    return f, zs


@njit(cache=True, error_model="numpy")
def _dahl_history(v, dt, z0, sigma, coulomb):
    n = v.shape[0]
    f = np.empty(n)
    z = z0
    for k in range(n):
        f[k] = sigma * z
        z = lugre_z_step(z, v[k], dt, sigma, coulomb)
    return f


class FrictionModel:
    """Interface: ``force(velocity, dt)`` for a sampled history, ``steady_state(velocity)``."""

    name = "friction"

    def force(self, velocity, dt: float) -> np.ndarray:  # pragma: no cover - interface
        """Friction force along a sampled velocity history.

        Parameters
        ----------
        velocity : array_like
            Piston velocity samples [m/s].
        dt : float
            Sample interval [s] (ignored by memoryless models).

        Returns
        -------
        numpy.ndarray
            Friction force at each sample [N].
        """
        raise NotImplementedError

    def steady_state(self, velocity) -> np.ndarray:  # pragma: no cover - interface
        """Steady-state friction force at constant velocity.

        Parameters
        ----------
        velocity : array_like
            Piston velocity [m/s].

        Returns
        -------
        numpy.ndarray
            Friction force [N].
        """
        raise NotImplementedError


@dataclass
class LuGre(FrictionModel):
    """LuGre model, eq. 5.5-5.7 (parameters of table 5.1 and section 5.3)."""

    alpha0: float = 89.0
    alpha1: float = 184.0
    alpha2: float = 920.0
    v_s: float = 5.8e-3
    sigma0: float = 4.0e4
    sigma1: float = 1.0e4
    z0: float = 0.0
    name = "lugre"

    @classmethod
    def from_parameters(cls, p) -> "LuGre":
        """LuGre model from a parameter mapping.

        Parameters
        ----------
        p : mapping
            ``alpha0``, ``alpha1`` [N], ``alpha2`` [N s/m], ``v_s`` [m/s], ``sigma0`` [N/m] and
            ``sigma1`` [N s/m], e.g. a :class:`~hydraulic_ros.model.parameters.PlantParameters`.

        Returns
        -------
        LuGre
            The model, bristle state starting at 0 m.
        """
        return cls(p["alpha0"], p["alpha1"], p["alpha2"], p["v_s"], p["sigma0"], p["sigma1"])

    def force(self, velocity, dt: float) -> np.ndarray:
        """LuGre friction force along a velocity history (eq. 5.5-5.7), from the bristle state ``z0``.

        Parameters
        ----------
        velocity : array_like
            Piston velocity samples [m/s].
        dt : float
            Sample interval [s] of the explicit bristle update.

        Returns
        -------
        numpy.ndarray
            Friction force at each sample [N].
        """
        v = np.ascontiguousarray(velocity, dtype=float)
        f, _ = _lugre_history(v, float(dt), self.z0, self.alpha0, self.alpha1, self.alpha2, self.v_s, self.sigma0, self.sigma1)
        return f

    def bristle_state(self, velocity, dt: float) -> np.ndarray:
        """Bristle deflection along a velocity history (eq. 5.5), from ``z0``.

        Parameters
        ----------
        velocity : array_like
            Piston velocity samples [m/s].
        dt : float
            Sample interval [s] of the explicit bristle update.

        Returns
        -------
        numpy.ndarray
            Bristle deflection ``z`` at each sample, before that sample's update [m].
        """
        v = np.ascontiguousarray(velocity, dtype=float)
        _, z = _lugre_history(v, float(dt), self.z0, self.alpha0, self.alpha1, self.alpha2, self.v_s, self.sigma0, self.sigma1)
        return z

    def steady_state(self, velocity) -> np.ndarray:
        """Steady-state LuGre force, the Stribeck map eq. 5.12.

        Parameters
        ----------
        velocity : array_like
            Piston velocity [m/s].

        Returns
        -------
        numpy.ndarray
            Friction force [N].
        """
        v = np.asarray(velocity, dtype=float)
        return np.vectorize(lambda x: stribeck_map(x, self.alpha0, self.alpha1, self.alpha2, self.v_s))(v)

    @property
    def stiction(self) -> float:
        """Breakaway force alpha0 + alpha1 [N]."""
        return self.alpha0 + self.alpha1


@dataclass
class StribeckMap(FrictionModel):
    """Static Stribeck map, eq. 5.12 (the LuGre steady state); memoryless."""

    alpha0: float = 89.0
    alpha1: float = 184.0
    alpha2: float = 920.0
    v_s: float = 5.8e-3
    name = "stribeck"

    def force(self, velocity, dt: float = 0.0) -> np.ndarray:
        """Stribeck friction force at each sample (memoryless: the steady state).

        Parameters
        ----------
        velocity : array_like
            Piston velocity samples [m/s].
        dt : float, optional
            Sample interval [s]; ignored.

        Returns
        -------
        numpy.ndarray
            Friction force [N].
        """
        return self.steady_state(velocity)

    def steady_state(self, velocity) -> np.ndarray:
        """Stribeck map eq. 5.12: ``(alpha0 + alpha1 exp(-(v/v_s)^2)) sgn(v) + alpha2 v``.

        Parameters
        ----------
        velocity : array_like
            Piston velocity [m/s].

        Returns
        -------
        numpy.ndarray
            Friction force [N] (0 N at v = 0).
        """
        v = np.asarray(velocity, dtype=float)
        sgn = np.sign(v)
        return (self.alpha0 + self.alpha1 * np.exp(-(v / self.v_s) ** 2)) * sgn + self.alpha2 * v


@dataclass
class ClassicalStatic(FrictionModel):
    """Classical model eq. 4.6: F_s at rest, F_c sgn(v) + viscous v when moving.

    At rest the force is the stiction ``F_s`` in the direction of
    ``applied_force_sign`` (the direction it opposes); a history treats
    ``|v| < zero_velocity`` as rest."""

    stiction: float = 273.0
    coulomb: float = 89.0
    viscous: float = 920.0
    zero_velocity: float = 1e-6
    name = "classical"

    def force(self, velocity, dt: float = 0.0) -> np.ndarray:
        """Classical friction force at each sample (memoryless: the steady state).

        Parameters
        ----------
        velocity : array_like
            Piston velocity samples [m/s].
        dt : float, optional
            Sample interval [s]; ignored.

        Returns
        -------
        numpy.ndarray
            Friction force [N].
        """
        return self.steady_state(velocity)

    def steady_state(self, velocity) -> np.ndarray:
        """Coulomb plus viscous force when moving, 0 N at rest (``|v| < zero_velocity``).

        Parameters
        ----------
        velocity : array_like
            Piston velocity [m/s].

        Returns
        -------
        numpy.ndarray
            Friction force [N]; use :meth:`breakaway` for the force at rest.
        """
        v = np.asarray(velocity, dtype=float)
        moving = np.abs(v) >= self.zero_velocity
        return np.where(moving, self.coulomb * np.sign(v) + self.viscous * v, 0.0)

    def breakaway(self, applied_force) -> np.ndarray:
        """Friction at rest for an applied force: balances it up to the stiction."""
        f = np.asarray(applied_force, dtype=float)
        return np.clip(f, -self.stiction, self.stiction)


@dataclass
class Dahl(FrictionModel):
    """Dahl model eq. 4.10 (alpha = 1): ``z' = v - sigma |v| z / F_c``, ``F = sigma z``."""

    sigma: float = 4.0e4
    coulomb: float = 89.0
    z0: float = 0.0
    name = "dahl"

    def force(self, velocity, dt: float) -> np.ndarray:
        """Dahl friction force ``sigma z`` along a velocity history, from ``z0``.

        Parameters
        ----------
        velocity : array_like
            Piston velocity samples [m/s].
        dt : float
            Sample interval [s] of the explicit state update.

        Returns
        -------
        numpy.ndarray
            Friction force at each sample [N].
        """
        v = np.ascontiguousarray(velocity, dtype=float)
        return _dahl_history(v, float(dt), self.z0, self.sigma, self.coulomb)

    def steady_state(self, velocity) -> np.ndarray:
        """Steady-state Dahl force: the Coulomb level ``F_c sgn(v)``.

        Parameters
        ----------
        velocity : array_like
            Piston velocity [m/s].

        Returns
        -------
        numpy.ndarray
            Friction force [N].
        """
        v = np.asarray(velocity, dtype=float)
        return self.coulomb * np.sign(v)


FRICTION_MODELS = {"lugre": LuGre, "stribeck": StribeckMap, "classical": ClassicalStatic, "dahl": Dahl}
