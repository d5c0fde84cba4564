"""position_dependent_friction: friction (alpha0, alpha1) changing along the stroke: a gradient from
mid-stroke (``friction_position_gradient``, 1/m) or confined to a section of the bore, a Gaussian
bump of relative height ``height`` at ``position_m`` with full width at half height ``width_m``
(``friction_bump_height``, ``friction_bump_position``, ``friction_bump_width``); a controller
compensates it with a position-scheduled friction feed-forward.

Shows in the force balance as a friction error that depends on where the piston is (and flips
sign with the motion, unlike a load spring). Proven: shared recording c3 (a bump at 0.09 m: 0.0900 m, 12 mm
wide), generator (a gradient
of 4 1/m; a 12 mm bump)."""
import numpy as np

from ..fitting import Param
from .base import Effect, Variant

WIDTHS = (0.006, 0.012, 0.025, 0.05)  # m, bump widths tried when seeding the fit


def _guess(ev, variant):
    """Seeds for the bump: the centre and width (on a grid over the stroke the recording covers) whose
    small bump, fitted linearly, lowers the fit-span force residual most."""
    if variant.label != "bump":
        return None
    x = ev.positions_moved()
    lo, hi = float(np.quantile(x, 0.02)), float(np.quantile(x, 0.98))
    centres = np.arange(lo, hi + 1e-9, 0.004)
    scored = []
    for w in WIDTHS:
        for c in centres:
            gain, h = ev.linear_gain("force", {"plant:friction_bump_height": 0.2, "plant:friction_bump_position": c,
                                               "plant:friction_bump_width": w}, "plant:friction_bump_height")
            scored.append((gain, h, c, w))
    scored.sort(key=lambda s: -s[0])
    return [(float(np.clip(h, -0.8, 5.0)), float(c), float(w)) for _, h, c, w in scored[:2]]


def _inject(value, base):
    """A gradient [1/m] or a bump ``{"height", "position" [m], "width" [m]}``."""
    if isinstance(value, dict):
        return {"friction_bump_height": float(value["height"]), "friction_bump_position": float(value["position"]),
                "friction_bump_width": float(value["width"])}
    return {"friction_position_gradient": float(value)}


EFFECT = Effect(
    name="position_dependent_friction", kind="plant", subsystems=("force",),
    variants=(
        Variant("gradient", (Param("gradient", "plant:friction_position_gradient", "1/m", -20.0, 20.0, 0.5,
                                   grid=(-5.0, -1.5, 1.5, 5.0)),), report=(("form", "gradient"),)),
        Variant("bump", (Param("height", "plant:friction_bump_height", "", -0.9, 10.0, 0.05),
                         Param("position_m", "plant:friction_bump_position", "m", 0.0, 0.1524, 0.003),
                         Param("width_m", "plant:friction_bump_width", "m", 0.002, 0.15, 0.003, log=True)),
                report=(("form", "bump"),), rank=1),
    ),
    signature="force-balance residual while sliding that depends on the position and flips sign with the motion",
    separating_test="constant-velocity strokes over the full length both ways: friction force versus position",
    meaning="friction varies along the stroke", lookalikes=("load_spring", "friction_drift"), guess=_guess,
    example={"height": 0.8, "position": 0.09, "width": 0.012},
    example_source="shared recording c3: a bump at 90 mm", injection=_inject,
    compensation="a position-scheduled friction level in the estimator's LuGre g",
    compensating_parameters=("friction_position_gradient", "friction_bump_height", "friction_bump_position",
                             "friction_bump_width"))
