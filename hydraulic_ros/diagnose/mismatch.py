"""Where the baseline misses a recording: channel, time window and regime in plain words."""
from __future__ import annotations

import numpy as np

from .channels import CHANNELS
from .statistics import BLOCK, channel_statistics
from .thresholds import MISMATCH_WINDOW_RATIO


def classify_regime(rec, signals, s0: int, s1: int, stroke: float) -> str:
    """Plain-words regime of samples ``s0..s1``: motion, spool opening, part of the stroke, run time.

    Parameters
    ----------
    rec : Recording
        The recording (its length decides "late in the run").
    signals : SmoothedSignals
        Smoothed velocity ``v_p`` [m/s], position ``x_p`` [m] and spool ``x_v`` [V].
    s0, s1 : int
        First and last sample of the stretch.
    stroke : float
        Cylinder stroke [m] (lower/upper third of it).

    Returns
    -------
    str
        E.g. ``"moving up, high flow, mid-stroke"``.
    """
    v = signals.v_p[s0:s1 + 1]
    xv = signals.x_v[s0:s1 + 1]
    xp = signals.x_p[s0:s1 + 1]
    parts = []
    still = np.mean(np.abs(v) < 1e-3)
    if still > 0.7:
        parts.append("piston holding position")
    else:
        up, down = np.mean(v > 1e-3), np.mean(v < -1e-3)
        parts.append("moving up" if up > 2 * down else "moving down" if down > 2 * up else "moving up and down")
    axv = np.abs(xv)
    if np.mean(axv < 0.3) > 0.7:
        parts.append("spool near zero")
    elif np.mean(axv > 5.0) > 0.3:
        parts.append("high flow")
    mx = float(np.mean(xp))
    parts.append("lower part of the stroke" if mx < stroke / 3 else "upper part of the stroke" if mx > 2 * stroke / 3
                 else "mid-stroke")
    if s0 > 0.75 * rec.n:
        parts.append("late in the run")
    return ", ".join(parts)


class SmoothedSignals:
    """The smoothed signals :func:`classify_regime` reads: ``v_p`` [m/s], ``x_p`` [m], ``x_v`` [V]."""

    def __init__(self, model):
        from .sensors import SensorArtefacts

        kin = model.kinematics(SensorArtefacts())
        self.v_p, self.x_p, self.x_v = kin.v, kin.xs, model.x_v


def mismatch_windows(model, base, noise: dict, stroke: float, top: int = 8) -> list:
    """Validation windows (and, for the force balance, stretches of the same length) whose block ratio
    exceeds :data:`~.thresholds.MISMATCH_WINDOW_RATIO`, merged where adjacent, with their regime.

    Parameters
    ----------
    model : BalanceModel
        The recording's balance model.
    base : dict
        The baseline's held-out evaluation (``res``: validation-span residual per channel).
    noise : dict
        Per-channel :class:`.noise.ChannelNoise` the block ratio is judged against.
    stroke : float
        Cylinder stroke [m].
    top : int
        Rows returned at most, largest share of the excess first.

    Returns
    -------
    list of dict
        ``channel``, ``t_start``/``t_end`` [s], ``regime``, ``share`` of the channel's excess block
        ratio, ``excess_over_noise`` (mean block ratio of the merged windows).
    """
    sp = model.spans["val"]
    rows = []
    L = model.window
    signals = SmoothedSignals(model)
    for c in CHANNELS:
        r = base["res"][c]
        if r.ndim == 1:
            nw = r.size // L
            r = r[:nw * L].reshape(nw, L)
            starts = sp.start + np.arange(nw) * L
        else:
            starts = sp.windows
        ratios = []
        for row in r:
            st = channel_statistics(row, noise[c].level, block_sigma=noise[c].block_sigma(BLOCK))
            ratios.append(st["block_ratio"] if np.isfinite(st["block_ratio"]) else 0.0)
        ratios = np.asarray(ratios)
        flagged = np.flatnonzero(ratios > MISMATCH_WINDOW_RATIO)
        groups = []
        for k in flagged:
            if groups and k == groups[-1][-1] + 1:
                groups[-1].append(k)
            else:
                groups.append([k])
        tot = float(np.sum(np.maximum(ratios - 1.0, 0.0)))
        for g in groups:
            s0, s1 = int(starts[g[0]]), int(starts[g[-1]] + L - 1)
            s1 = min(s1, model.n - 1)
            rows.append({"channel": c, "t_start": float(model.rec.t[s0]), "t_end": float(model.rec.t[s1]),
                         "regime": classify_regime(model.rec, signals, s0, s1, stroke),
                         "share": float(np.sum(ratios[g] - 1.0) / tot) if tot > 0 else 0.0,
                         "excess_over_noise": float(np.mean(ratios[g]))})
    rows.sort(key=lambda r: -r["share"] * r["excess_over_noise"])
    return rows[:top]
