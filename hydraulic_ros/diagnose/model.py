"""The recording cut into fit and validation spans, and the balance residuals of a model on them.

:class:`BalanceModel` holds the measured signals (mains hum removed), the windows of the
hydraulic replay, the force-balance segments and the noise levels, and gives, for a
parameter set and sensor artefacts, the residual of each channel on a span:

- ``x_v`` [V]: measured spool minus the valve model driven by the command;
- ``p1``, ``p2`` [Pa]: measured minus the hydraulic replay (windows of ``WINDOW`` samples,
  each window's initial pressures estimated with it);
- ``force`` [N]: the force-balance equation error on the samples outside bursts.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import savgol_filter

from .balances import (Kinematics, burst_mask, force_kernel, hydraulic_kernel, segment_bounds, segments,
                       valve_prediction, window_residuals)
from .channels import CHANNELS, SUBSYSTEM_CHANNELS  # noqa: F401 - re-exported for the effect modules
from .noise import ChannelNoise, white_noise_std
from .sensors import SensorArtefacts, find_mains_hum, position_from_lagged

WINDOW = 500  # samples per hydraulic replay window
N_SUB = 1  # substeps per sample of the hydraulic replay (2 changes it by < 0.5 Pa)
Z_ITER = 3  # Gauss-Newton steps for each force segment's initial bristle state
P0_PRIOR = 0.3  # prior std of a window's initial pressure, in units of the pressure noise


@dataclass
class Span:
    name: str
    start: int
    stop: int
    windows: np.ndarray  # hydraulic window starts


class BalanceModel:
    """Signals, spans and residuals of one recording (see module docstring)."""

    def __init__(self, rec, stroke: float, fit_fraction: float = 0.6, window: int = WINDOW):
        self.rec = rec
        self.dt = float(rec.dt)
        self.n = rec.n
        self.window = int(window)
        self.u = np.ascontiguousarray(rec.u, float)
        self.x_v = np.ascontiguousarray(rec.x_v, float)
        self.x_p = np.ascontiguousarray(rec.x_p, float)
        self.p_meas = {"p1": np.asarray(rec.p1, float), "p2": np.asarray(rec.p2, float)}
        self.p = dict(self.p_meas)
        self.hum = {}
        self.n_fit = int(fit_fraction * self.n)
        L = self.window
        self.spans = {
            "fit": Span("fit", 0, self.n_fit, np.arange(0, self.n_fit - L + 1, L)),
            "val": Span("val", self.n_fit, self.n, np.arange(self.n_fit, self.n - L + 1, L)),
        }
        self.position_noise = white_noise_std(self.x_p)
        self.bad = burst_mask(self.x_p, self.dt, stroke)
        self.seg, self.n_seg = segments(self.bad, cuts=(self.n_fit,))
        self.seg_start, self.seg_stop = segment_bounds(self.seg, self.n_seg)
        self._kin = {}
        self._valve = {}
        self._set_noise()

    # -- preprocessing --------------------------------------------------------
    def _set_noise(self):
        """A first noise estimate from the signals themselves (white, robust second differences);
        the force balance's follows from the pressure sensors' until :meth:`set_noise` is called."""
        self.noise = {c: ChannelNoise.white(max(white_noise_std(x), 1e-12)) for c, x in
                      (("x_v", self.x_v), ("p1", self.p["p1"]), ("p2", self.p["p2"]))}
        self.noise["force"] = None
        self.p_smooth = {c: savgol_filter(self.p[c], 21, 2) for c in ("p1", "p2")}

    @property
    def sigma(self) -> dict:
        """Per-channel marginal noise level (channel unit; ``force`` None until estimated)."""
        return {c: (n.level if n is not None else None) for c, n in self.noise.items()}

    def set_noise(self, noise: dict) -> None:
        """Set the channels' noise models (:class:`~.noise.ChannelNoise`, e.g. estimated from a
        residual by :func:`.noise.estimate_noise`)."""
        self.noise.update({c: n for c, n in noise.items() if n is not None})

    def set_noise_from(self, res: dict) -> dict:
        """Noise level of each channel from a residual's white part (robust second differences):
        the signals' own second differences also hold fast plant motion (a burst), the residual of
        a good model holds the sensor noise."""
        for c, r in res.items():
            s = white_noise_std(np.asarray(r).ravel())
            if np.isfinite(s) and s > 0:
                self.noise[c] = ChannelNoise.white(s)
        return dict(self.noise)

    def remove_mains_hum(self, params) -> dict:
        """Find a mains line in each pressure channel's hydraulic residual (``params``' model: the
        plant's own content at that frequency is predicted, the hum is not) and remove it from the
        measured signal. Returns {channel: {frequency_hz, amplitude_pa, phase_rad}} for the channels
        with hum."""
        self.p = dict(self.p_meas)
        self._set_noise()
        res = self.residuals(params, SensorArtefacts(), "all", ("hydraulic",))
        t = self.rec.t - self.rec.t[0]
        found = {}
        idx = self.window_index(self._all_windows()).ravel()
        for c in ("p1", "p2"):
            r = np.zeros(self.n)
            ok = np.zeros(self.n, dtype=bool)
            r[idx] = res[c].ravel()
            ok[idx] = True
            hp = r - savgol_filter(r, 101, 3)
            ok &= np.abs(hp) < 4.0 * white_noise_std(hp[ok]) * np.sqrt(6.0 / 5.0)  # spikes of a poor model out
            h = find_mains_hum(r, t, ok)
            if h is None:
                continue
            ph = 2 * np.pi * h["frequency_hz"] * t + h["phase_rad"]
            self.p[c] = self.p_meas[c] - h["amplitude"] * np.cos(ph)
            found[c] = {"frequency_hz": h["frequency_hz"], "amplitude_pa": h["amplitude"],
                        "phase_rad": h["phase_rad"], "line_over_spectrum": h["line_over_spectrum"]}
        self.hum = found
        self._set_noise()
        return found

    # -- pieces -----------------------------------------------------------------
    def _all_windows(self):
        return np.concatenate([self.spans["fit"].windows, self.spans["val"].windows])

    def window_index(self, starts) -> np.ndarray:
        """Sample indices (windows x samples) of the hydraulic windows starting at ``starts``."""
        return np.asarray(starts)[:, None] + np.arange(self.window)[None, :]

    def kinematics(self, art: SensorArtefacts) -> Kinematics:
        key = (art.position_lag, art.position_lag_order)
        k = self._kin.get(key)
        if k is None:
            if len(self._kin) > 16:
                self._kin.clear()
            x = position_from_lagged(self.x_p, self.dt, art.position_lag, art.position_lag_order)
            k = self._kin[key] = Kinematics(self.x_p, self.dt, self.position_noise, art.position_lag,
                                            art.position_lag_order, x=x)
        return k

    def valve(self, params) -> np.ndarray:
        key = (params["tau"], params["tau_d"], params["valve_delay"], params["u_max"])
        v = self._valve.get(key)
        if v is None:
            if len(self._valve) > 16:
                self._valve.clear()
            v = self._valve[key] = valve_prediction(params, self.u, self.x_v[0], self.dt)
        return v

    def force_noise(self, art: SensorArtefacts, params) -> ChannelNoise:
        """Noise model of the force residual [N]: as estimated from a residual, else white at the
        level the pressure sensors' noise gives (``A1 sigma_p1``, ``A2 sigma_p2``)."""
        if self.noise.get("force") is not None:
            return self.noise["force"]
        a1, a2 = params.area_1, params.area_2
        return ChannelNoise.white(float(np.hypot(a1 * self.noise["p1"].level / art.gain_p1,
                                                 a2 * self.noise["p2"].level / art.gain_p2)))

    # -- residuals ----------------------------------------------------------------
    def residuals(self, params, art: SensorArtefacts, span: str, subsystems=("valve", "hydraulic", "force")) -> dict:
        """Residual per channel on ``span`` ("fit", "val" or "all"): ``x_v`` (samples), ``p1``/``p2``
        (windows x samples), ``force`` (samples, NaN where left out)."""
        if span == "all":
            a, b, starts = 0, self.n, self._all_windows()
        else:
            sp = self.spans[span]
            a, b, starts = sp.start, sp.stop, sp.windows
        out = {}
        if "valve" in subsystems:
            out["x_v"] = self.x_v[a:b] - self.valve(params)[a:b]
        kin = None
        if "hydraulic" in subsystems:
            kin = self.kinematics(art)
            out.update(self._hydraulic(params, art, kin, starts))
        if "force" in subsystems:
            kin = kin or self.kinematics(art)
            out["force"] = self._force(params, art, kin, a, b)
        return out

    def _measured_windows(self, starts):
        """Measured pressures cut into the windows (cached per window set)."""
        key = (starts[0], starts[-1], len(starts)) if len(starts) else (0, 0, 0)
        cache = self.__dict__.setdefault("_meas_cache", {})
        if cache.get("key") != (key, id(self.p["p1"]), id(self.p["p2"])):
            idx = self.window_index(starts)
            cache["key"] = (key, id(self.p["p1"]), id(self.p["p2"]))
            cache["meas"] = np.ascontiguousarray(np.stack([self.p["p1"][idx], self.p["p2"][idx]], axis=2))
            cache["p0"] = np.stack([self.p_smooth["p1"][starts], self.p_smooth["p2"][starts]], axis=1)
            cache["starts"] = np.ascontiguousarray(starts, np.int64)
        return cache

    def _hydraulic(self, params, art, kin, starts):
        L = self.window
        nw = len(starts)
        g = np.array([art.gain_p1, art.gain_p2])
        off = np.array([art.offset_p1, art.offset_p2])
        mw = self._measured_windows(starts)
        p0 = np.ascontiguousarray((mw["p0"] - off) / g)
        out = np.empty((nw, L, 2))
        sens = np.empty((nw, L, 2, 2))
        hydraulic_kernel(params.to_array(), self.x_v, kin.x, 0.0, self.dt, mw["starts"], L, N_SUB, p0, out, sens)
        w = 1.0 / np.array([self.noise["p1"].level, self.noise["p2"].level]) ** 2
        r = np.empty_like(out)
        window_residuals(mw["meas"], out, sens, g, off, w, 1.0 / P0_PRIOR ** 2, r)
        return {"p1": r[:, :, 0], "p2": r[:, :, 1]}

    def _force(self, params, art, kin, a, b):
        p1 = np.ascontiguousarray(art.true_pressure(self.p["p1"], "p1"))
        p2 = np.ascontiguousarray(art.true_pressure(self.p["p2"], "p2"))
        res = np.full(self.n, np.nan)
        zs = np.empty(self.n)
        inside = (self.seg_start >= a) & (self.seg_stop <= b)
        force_kernel(params.to_array(), kin.xs, kin.vf, kin.speed, kin.a, p1, p2, 0.0, self.dt,
                     np.ascontiguousarray(self.seg_start[inside]), np.ascontiguousarray(self.seg_stop[inside]),
                     Z_ITER, res, zs)
        return res[a:b]
