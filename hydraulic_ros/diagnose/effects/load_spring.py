"""load_spring: an external elastic load on the rod, force -k (x_p - x0) (plant extensions
``load_spring_stiffness``, ``load_spring_position``); a controller compensates it with a
position-dependent force feed-forward.

Shows in the force balance as a load that changes linearly with the position. Look-alikes:
a payload (constant load), friction drift (when the position drifts with run time), position-
dependent friction (but friction flips sign with the motion, a spring does not).
Proven: shared recording c4 (4000 N/m: 3988 N/m, relaxed at 0.070 m), generator (3000 N/m)."""
import numpy as np

from ..fitting import Param
from .base import Effect, Variant


def _guess(ev, variant):
    """Stiffness and relaxed position from the linearised fit (calibration profiled out): the spring
    force k (x - x0) is a force proportional to x - x_mid plus a constant, both linear."""
    _, x = ev.force_residual_and_position()
    xm = float(np.mean(x))
    k0, dx = 1000.0, 0.01
    _, (a, b) = ev.linear_fit("force", [{"plant:load_spring_stiffness": k0, "plant:load_spring_position": xm},
                                        {"plant:load_spring_stiffness": k0, "plant:load_spring_position": xm + dx}])
    # k (x - x0) = (a + b) k0 (x - xm) - b k0 dx
    k = (a + b) * k0
    if k <= 10.0:
        return [(500.0, xm)]
    x0 = xm + b * k0 * dx / k
    return [(float(k), float(np.clip(x0, -0.45, 0.65)))]


def _inject(value, base):
    """``(stiffness [N/m], relaxed position [m])``."""
    k, x0 = value
    return {"load_spring_stiffness": float(k), "load_spring_position": float(x0)}


EFFECT = Effect(
    name="load_spring", kind="plant", subsystems=("force",),
    variants=(Variant("", (Param("stiffness", "plant:load_spring_stiffness", "N/m", 0.0, 1e6, 500.0),
                           Param("position", "plant:load_spring_position", "m", -0.5, 0.7, 0.01))),),
    signature="a load in the force balance that grows linearly with the position, the same moving up or down",
    separating_test="hold the piston at two heights: a spring's load differs by k * dx, a mass's does not",
    meaning="external elastic load on the rod", lookalikes=("payload_mass", "friction_drift",
                                                           "position_dependent_friction"),
    guess=_guess,
    example=(4000.0, 0.07), example_source="shared recording c4: 4000 N/m relaxed at 70 mm", injection=_inject,
    compensation="the spring's -k v / m in f_hat and its force in the estimator",
    compensating_parameters=("load_spring_stiffness", "load_spring_position"))
