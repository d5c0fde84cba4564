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
from scipy.signal import savgol_coeffs, savgol_filter

from .balances import (LINE_NEGLIGIBLE, Kinematics, burst_mask, chambers_behind_hoses, chambers_from_ports, force_kernel, hydraulic_kernel,
                       hydraulic_line_kernel, load_coupling_force, segment_bounds, segments, valve_prediction,
                       window_residuals)
from ..model.parameters import IDX_LOAD_F, IDX_LOAD_M, IDX_LOAD_Z
from .channels import CHANNELS
from .noise import ChannelNoise, white_noise_std
from .sensors import SensorArtefacts, find_mains_hum, position_from_lagged

WINDOW = 500  # samples per hydraulic replay window
_LOAD_IDX = [IDX_LOAD_M, IDX_LOAD_F, IDX_LOAD_Z]  # plant-array slots the rigid force balance does not read
N_SUB = 1  # substeps per sample of the hydraulic replay (2 changes it by < 0.5 Pa)
Z_ITER = 3  # Gauss-Newton steps for each force segment's initial bristle state
START_SMOOTHER = (21, 2)  # Savitzky-Golay window and order of a hydraulic window's start-pressure estimate


@dataclass
class Span:
    """A span of the recording: samples ``start``..``stop`` and its hydraulic windows' first samples."""
    name: str
    start: int
    stop: int
    windows: np.ndarray  # hydraulic window starts


def _same_artefacts(a, b) -> bool:
    """Equal sensor artefacts (False when a field is an array and they cannot be compared at once)."""
    if a is b:
        return True
    try:
        return bool(a == b)
    except ValueError:
        return False


class BalanceModel:
    """Signals, spans and residuals of one recording (see module docstring)."""

    def __init__(self, rec, stroke: float, fit_fraction: float = 0.6, window: int = WINDOW, spikes=None):
        self.rec = rec
        # samples whose measurement was a spike (replaced in ``rec``): left out of the residuals of
        # the channel and of the force balance, which reads the pressures (a position spike, replaced,
        # leaves the smoothed kinematics as they were)
        self.spike_samples = {c: np.zeros(0, dtype=np.int64) for c in CHANNELS}
        for c, idx in (spikes or {}).items():
            for m in {"x_v": ("x_v",), "p1": ("p1", "force"), "p2": ("p2", "force")}.get(c, ()):
                self.spike_samples[m] = np.union1d(self.spike_samples[m], np.asarray(idx, dtype=np.int64))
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
        self.p_smooth = {c: savgol_filter(self.p[c], *START_SMOOTHER) for c in ("p1", "p2")}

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
            vals = res[c].ravel()
            good = np.isfinite(vals)  # a spike's sample is left out
            r[idx[good]] = vals[good]
            ok[idx[good]] = True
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
        """The piston's kinematics under the sensor artefacts ``art``: the LVDT's nonlinearity undone
        on the samples (its exact inverse), then its lag (cached per artefact set)."""
        key = (art.position_lag, art.position_lag_order, art.position_quadratic, art.position_centre)
        k = self._kin.get(key)
        if k is None:
            if len(self._kin) > 16:
                self._kin.clear()
            y = self.x_p if art.position_quadratic == 0.0 else np.asarray(art.true_position(self.x_p), float)
            x = position_from_lagged(y, self.dt, art.position_lag, art.position_lag_order)
            k = self._kin[key] = Kinematics(y, self.dt, self.position_noise, art.position_lag,
                                            art.position_lag_order, x=x)
        return k

    def valve(self, params) -> np.ndarray:
        """The spool position [V] the valve model predicts from the command (its lag, delay and limit), cached per parameter set."""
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
        for c, r in out.items():
            k = self.spike_samples[c]
            if k.size:
                self._leave_out(c, r, k, a, b, starts)
        return out

    def _leave_out(self, channel, r, k, a, b, starts) -> None:
        """Set the residual samples ``k`` (sample indices) of ``channel`` to NaN (in place)."""
        if r.ndim == 1:
            k = k[(k >= a) & (k < b)]
            r[k - a] = np.nan
            return
        w = np.searchsorted(starts, k, side="right") - 1
        i = k - np.asarray(starts)[np.clip(w, 0, None)]
        ok = (w >= 0) & (i < self.window)
        r[w[ok], i[ok]] = np.nan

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
        prior = np.broadcast_to(self._start_prior(), (nw, 2))
        if params["line_resistance"] >= LINE_NEGLIGIBLE:  # chambers behind hoses, the sensors at the ports
            c1, c2 = np.empty(len(starts)), np.empty(len(starts))  # a window starts from its chambers' pressures
            chambers_from_ports(params.to_array(), np.ascontiguousarray(self.x_v[starts]),
                                np.ascontiguousarray(p0[:, 0]), np.ascontiguousarray(p0[:, 1]), c1, c2)
            ports = p0
            p0 = np.ascontiguousarray(np.stack([c1, c2], axis=1))
            hydraulic_line_kernel(params.to_array(), self.x_v, kin.x, 0.0, self.dt, mw["starts"], L, p0, ports, out,
                                  sens)
        else:
            hydraulic_kernel(params.to_array(), self.x_v, kin.x, 0.0, self.dt, mw["starts"], L, N_SUB, p0, out, sens)
        r = np.empty_like(out)
        window_residuals(mw["meas"], out, sens, g, off, self._window_noise(), np.ascontiguousarray(prior), r)
        return {"p1": r[:, :, 0], "p2": r[:, :, 1]}

    def _start_prior(self) -> np.ndarray:
        """Inverse variance [1/Pa^2] of each pressure channel's window-start estimate (the smoothed
        measurement, :data:`START_SMOOTHER`) under the channel's noise model: about (0.4 sigma)^-2 for white
        noise, (sigma)^-2 for strongly correlated noise, whose samples the smoother cannot average out."""
        c = savgol_coeffs(*START_SMOOTHER)
        k = np.arange(c.size)
        out = []
        for ch in ("p1", "p2"):
            gamma = self.noise[ch].autocovariance(k[:, None] - k[None, :])
            out.append(1.0 / max(float(c @ gamma @ c), 1e-300))
        return np.array(out)

    def _window_noise(self) -> np.ndarray:
        """The pressure channels' ARMA(1,1) innovations filters (2 x 4), as :func:`.balances.window_residuals` takes them."""
        return np.ascontiguousarray(np.stack([self.noise["p1"].arma(), self.noise["p2"].arma()]))

    def hydraulic_flow_response(self, params, art, span: str, flow) -> dict:
        """How the hydraulic balance's residual on ``span`` changes with an extra flow into the chambers
        (linearised about ``params``): for ``flow`` (n x 2, m^3/s into chamber 1 and 2 per sample) the
        change of the ``p1``/``p2`` residuals (windows x samples, Pa), each window's initial pressures
        re-estimated as the residual itself does.

        The replay's sensitivity to its initial pressures, ``S(k) = dp(k)/dp0``, is also its state
        transition: a rate perturbation ``g(j) = beta/V(j) flow(j)`` moves the pressures by
        ``S(k) sum_{j<k} S(j)^-1 g(j) dt``."""
        sp = self.spans[span]
        starts = sp.windows
        L = self.window
        kin = self.kinematics(art)
        g = np.array([art.gain_p1, art.gain_p2])
        off = np.array([art.offset_p1, art.offset_p2])
        mw = self._measured_windows(starts)
        p0 = np.ascontiguousarray((mw["p0"] - off) / g)
        out = np.empty((len(starts), L, 2))
        sens = np.empty((len(starts), L, 2, 2))
        hydraulic_kernel(params.to_array(), self.x_v, kin.x, 0.0, self.dt, mw["starts"], L, N_SUB, p0, out, sens)
        idx = self.window_index(starts)
        x = kin.x[idx]
        v1 = params["dead_volume_1"] + params.area_1 * x
        v2 = params["dead_volume_2"] + params.area_2 * (params["stroke"] - x)
        f = np.asarray(flow, float)[idx]  # windows x L x 2
        rate = np.stack([params["beta"] / v1 * f[..., 0], params["beta"] / v2 * f[..., 1]], axis=2) * self.dt
        det = sens[..., 0, 0] * sens[..., 1, 1] - sens[..., 0, 1] * sens[..., 1, 0]
        inv = np.empty_like(sens)
        inv[..., 0, 0], inv[..., 1, 1] = sens[..., 1, 1] / det, sens[..., 0, 0] / det
        inv[..., 0, 1], inv[..., 1, 0] = -sens[..., 0, 1] / det, -sens[..., 1, 0] / det
        c = np.einsum("wkij,wkj->wki", inv, rate)
        c = np.cumsum(c, axis=1) - c  # sum over j < k
        dp = np.einsum("wkij,wkj->wki", sens, c)
        dr = -g * dp  # the residual is measured minus predicted
        gs = g[None, None, :, None] * sens  # d(prediction)/d(p0), windows x L x 2 x 2
        # generalised least squares of the start correction, as window_residuals does it
        A = np.zeros((len(starts), 2, 2))
        b = np.zeros((len(starts), 2))
        for c, ch in enumerate(("p1", "p2")):
            nz = self.noise[ch]
            wr = nz.innovations(dr[..., c])
            ws = [nz.innovations(gs[..., c, i]) for i in range(2)]
            for i in range(2):
                b[:, i] += np.sum(ws[i] * wr, axis=1)
                for j in range(2):
                    A[:, i, j] += np.sum(ws[i] * ws[j], axis=1)
        A[:, 0, 0] += self._start_prior()[0]
        A[:, 1, 1] += self._start_prior()[1]
        d = np.linalg.solve(A, b[..., None])[..., 0]
        dr = dr - np.einsum("wkci,wi->wkc", gs, d)
        return {"p1": dr[:, :, 0], "p2": dr[:, :, 1]}

    def swapped(self) -> "BalanceModel":
        """This model with the fit and validation spans exchanged (the second fold of a two-fold
        held-out evaluation): fit on the validation span, judged on the fit span. Signals, noise
        models and caches are shared."""
        import copy

        other = copy.copy(self)
        other.spans = {"fit": self.spans["val"], "val": self.spans["fit"]}
        other._meas_cache = {}
        return other

    def with_position(self, x_p) -> "BalanceModel":
        """This model with the measured position replaced by ``x_p`` [m] (burst mask and segments kept,
        so that residuals keep their shape): how a position-sensor term changes the balances."""
        import copy

        other = copy.copy(self)
        other.x_p = np.ascontiguousarray(x_p, float)
        other._kin = {}
        other._meas_cache = {}
        return other

    def with_extra_force(self, force) -> "BalanceModel":
        """This model with an extra force ``force`` [N] (per sample, + in the direction of x_p) on the
        piston: the force balance as if chamber 1's pressure pushed ``force / A1`` more, so that the
        per-segment bristle states are estimated with it (a static force is carried by the bristles,
        not by a residual offset). How a force term of the proposal's library changes the force balance.
        The hydraulic balance is unchanged."""
        import copy

        other = copy.copy(self)
        other.force_offset = np.ascontiguousarray(force, float)
        return other

    force_offset = None  # extra force on the piston [N] per sample (with_extra_force), None: none

    def _behind_hoses(self, P, art, kin, p1, p2):
        """The chambers' pressures behind the hoses: the measured ports less the hose drop, the drop
        from the smoothed ports (:func:`.balances.chambers_behind_hoses` lags the chambers behind the
        ports by ``R V / beta``: fed the raw ports it would also low-pass their noise, and a force
        balance judged against the raw pressures' noise would gain from that smoothing alone)."""
        s1 = np.ascontiguousarray(art.true_pressure(self.p_smooth["p1"], "p1"))
        s2 = np.ascontiguousarray(art.true_pressure(self.p_smooth["p2"], "p2"))
        c1, c2 = np.empty(1), np.empty(1)
        chambers_from_ports(P, self.x_v[:1], s1[:1], s2[:1], c1, c2)
        q1, q2 = np.empty_like(s1), np.empty_like(s2)
        chambers_behind_hoses(P, kin.xs, kin.vf, s1, s2, 0.0, self.dt, np.array([c1[0], c2[0]]), q1, q2)
        return p1 - (s1 - q1), p2 - (s2 - q2)

    def _force(self, params, art, kin, a, b):
        P = params.to_array()
        rigid = self._rigid_force(P, params, art, kin, a, b)
        if params["load_mass"] > 0.0:  # a load on a compliant coupling, driven by the piston
            return rigid - load_coupling_force(P, kin.x, kin.vf, kin.a, self.dt)[a:b]
        return rigid

    def _rigid_force(self, P, params, art, kin, a, b):
        """The rigid piston's force residual on [a, b) (a fresh array). The last one is kept: it does not
        depend on the load-coupling parameters, so the load's frequency scan and fits, which change only
        those, reuse it (same plant array less the load entries, same artefacts, kinematics, extra force
        and span)."""
        key = P.copy()
        key[_LOAD_IDX] = 0.0
        memo = self.__dict__.get("_rigid_memo")
        if (memo is not None and memo[1] is kin and memo[2] is self.force_offset and memo[3] == (a, b)
                and _same_artefacts(memo[4], art) and np.array_equal(memo[0], key)):
            return memo[5].copy()
        p1 = np.ascontiguousarray(art.true_pressure(self.p["p1"], "p1"))
        p2 = np.ascontiguousarray(art.true_pressure(self.p["p2"], "p2"))
        if params["line_resistance"] >= LINE_NEGLIGIBLE:  # the sensors read the ports: the chambers are behind the hoses
            p1, p2 = self._behind_hoses(P, art, kin, p1, p2)
        if self.force_offset is not None:
            p1 = np.ascontiguousarray(p1 + self.force_offset / params.area_1)
        res = np.full(self.n, np.nan)
        zs = np.empty(self.n)
        inside = (self.seg_start >= a) & (self.seg_stop <= b)
        force_kernel(P, kin.xs, kin.vf, kin.speed, kin.a, p1, p2, 0.0, self.dt,
                     np.ascontiguousarray(self.seg_start[inside]), np.ascontiguousarray(self.seg_stop[inside]),
                     Z_ITER, res, zs)
        out = res[a:b].copy()
        self._rigid_memo = (key, kin, self.force_offset, (a, b), art, out)
        return out.copy()
