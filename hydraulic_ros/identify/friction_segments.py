"""Segments of open-loop valve-step recordings, labelled for friction identification (thesis 5.2.2).

Each constant-command window of a recording is split into labelled segments,
each with the reason for its label:

``steady``
    Steady sliding: a point of the static map eq. 5.12. Only where the piston
    has travelled at least ``PRESLIDING_MULTIPLE`` pre-sliding distances
    ``d_ps = (alpha0 + alpha1)/sigma0`` since it started to move (or since its
    last slip), and enough relaxation lengths ``g(v)/sigma0`` that the bristle
    transient is below ``FRICTION_GAP_N`` (:class:`BristleScales`), and
    velocity and friction are stationary over a block of
    ``BLOCK_S`` (velocity within ``VELOCITY_TOLERANCE``, no friction trend
    above ``FRICTION_TOLERANCE_N``), and the position holds no periodic motion
    faster than the velocity estimate resolves (``oscillating`` below).
    Rationale: the bristle state of eq. 5.5 relaxes over the distance ``g(v)/sigma0``, which is ``d_ps`` at the
    slowest and ``alpha0/sigma0`` when sliding fast, so after ``3 d_ps`` the
    start-up transient of the friction is below ``exp(-3 (alpha0+alpha1)/g(v))``
    of the bristle force: 1e-4 when sliding well above ``v_s`` at the thesis'
    values, but still 5 % in slow sliding below ``v_s``: there the
    ``ln(2 g/FRICTION_GAP_N)`` relaxation lengths (35 mm at 3 mm/s for the
    thesis' values) decide. A slow creep over
    less than ``3 d_ps`` is still loading the bristles: its friction is not the
    map's.
``pre-sliding``
    Creep without slips that never travelled ``3 d_ps``: the bristles are
    still deflecting (friction rising), eq. 5.5 far from its steady state.
``stick-slip``
    From the first slip on: bursts of velocity far above the window's median
    between phases of creep.
``oscillating``
    A limit cycle: a block whose position, about its quadratic path, holds a
    periodic motion (:func:`periodic_motion`, a line in its periodogram)
    faster than the velocity estimate's window, carrying more than
    ``VELOCITY_TOLERANCE`` of the mean velocity. The ICI rule picks long
    windows there (the oscillation is a few um, about the LVDT noise, at each
    sample) and so averages it away, which made such blocks look steady; but
    their mean friction is not the map's at the mean velocity (a ~140 Hz cycle
    between 2 and 20 mm/s about 11 mm/s on a plant with sigma0 = 1e6 N/m,
    sigma1 = 3e3 N s/m: 5 N above eq. 5.12), and the momentum model, integrated
    along the averaged velocity, cannot follow it (2.6-10 N mean error there
    with the true parameters): in neither fit.
``transient``
    Moving, not stick-slip, not (yet) steady: breakaway and acceleration, or
    velocity/friction not stationary.
``at rest``
    The piston does not move (travel below the noise).
``end stop``
    Within ``END_MARGIN_M`` of an end of the stroke (end-stop forces are not
    friction): excluded from every fit.

The friction of a segment is the momentum balance over it:
``(integral of (p1 A1 - p2 A2 - m g) dt - m (v_end - v_start)) / T`` (eq. 5.4
plus the inertia, no second derivative of the position needed).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from .common import constant_runs, driving_force, noise_std
from .kinematics import PistonVelocity

#: travel, in pre-sliding distances (alpha0+alpha1)/sigma0, before a segment may count as steady sliding
PRESLIDING_MULTIPLE = 3.0
#: length of a steady-sliding block [s] (one point of the static map)
BLOCK_S = 0.5
#: velocity spread allowed in a steady block (``std / |mean|``)
VELOCITY_TOLERANCE = 0.05
#: friction change allowed over a steady block [N] (at least 3 noise standard errors of the trend)
FRICTION_TOLERANCE_N = 1.0
#: remaining bristle transient allowed in a steady block [N] (sets the travel needed, BristleScales)
FRICTION_GAP_N = 0.5
#: false-alarm probability per block of the periodic-motion (limit-cycle) test on the position
LINE_FALSE_ALARM = 1e-3
#: neighbouring ordinates above this multiple of the noise level belong to the line's band (exceeded by noise
#: alone with probability exp(-3) = 5 %)
LINE_EDGE = 3.0
#: samples closer than this to an end of the stroke are end-stop contact [m]
END_MARGIN_M = 1.0e-3
#: a slip is a burst of ``|v|`` above SLIP_FACTOR x the window's median ``|v|`` (and 10 noise stds above it)
SLIP_FACTOR = 3.0
#: bursts closer than this are one slip (a slip and its rebound) [s]
SLIP_MERGE_S = 0.05

LABELS = ("steady", "transient", "pre-sliding", "stick-slip", "oscillating", "at rest", "end stop")
DYNAMIC_LABELS = ("transient", "pre-sliding", "stick-slip")


@dataclass
class FrictionSegment:
    """One labelled stretch of a recording (samples ``i0 .. i1-1``).

    ``velocity`` mean piston velocity [m/s]; ``friction`` mean friction [N] by the
    momentum balance, ``friction_se`` its noise standard error [N]; ``travel``
    distance moved since motion onset or the last slip at the segment's end [m];
    ``n_slips``, ``peak_velocity``: for stick-slip segments, the number of slips and a lower bound of
    their peak velocity [m/s] (the fastest one-sample step of the position less its noise, :func:`_slip_bursts`);
    ``blocks``: for steady segments, the map points
    ``[t_start, t_end, velocity, friction, friction_se]``.
    """

    source: str
    label: str
    reason: str
    i0: int
    i1: int
    t_start: float
    t_end: float
    u: float
    velocity: float
    friction: float
    friction_se: float
    travel: float
    n_slips: int = 0
    peak_velocity: float = float("nan")
    blocks: list = field(default_factory=list)

    def to_dict(self) -> dict:
        """JSON-able segment (SI units): sample indices dropped, stick-slip fields only for stick-slip, blocks only when present."""
        d = asdict(self)
        d.pop("i0")
        d.pop("i1")
        if not self.blocks:
            d.pop("blocks")
        if self.label != "stick-slip":
            d.pop("n_slips")
            d.pop("peak_velocity")
        return d


@dataclass
class BristleScales:
    """Length scales of eq. 5.5 for the current friction estimate (alpha0 [N], alpha1 [N], v_s [m/s],
    sigma0 [N/m])."""

    alpha0: float
    alpha1: float
    v_s: float
    sigma0: float

    @property
    def presliding_distance(self) -> float:
        """(alpha0 + alpha1)/sigma0 [m]: the bristle deflection at breakaway."""
        return (self.alpha0 + self.alpha1) / self.sigma0

    def relaxation_length(self, v) -> float:
        """g(v)/sigma0 [m]: the travel over which z relaxes by 1/e at velocity ``v`` (eq. 5.5)."""
        return (self.alpha0 + self.alpha1 * np.exp(-(v / self.v_s) ** 2)) / self.sigma0

    def settling_travel(self, v) -> float:
        """Travel [m] after which the friction is within ``FRICTION_GAP_N`` of the map at velocity ``v``:
        at least ``PRESLIDING_MULTIPLE`` pre-sliding distances, and ``ln(2 g/gap)`` relaxation lengths
        (the bristles start anywhere between -g/sigma0 and g/sigma0)."""
        g = self.relaxation_length(v) * self.sigma0
        return max(PRESLIDING_MULTIPLE * self.presliding_distance,
                   np.log(max(2.0 * g / FRICTION_GAP_N, np.e)) * g / self.sigma0)


@dataclass
class RecordingSignals:
    """What the segmentation and the fits need of one recording."""

    source: str
    t: np.ndarray
    u: np.ndarray
    x: np.ndarray
    dt: float
    force: np.ndarray          # p1 A1 - p2 A2 - m g [N]
    force_noise: float         # white-noise std of ``force`` [N]
    velocity: PistonVelocity
    mass: float
    stroke: float


def recording_signals(rec, params, velocity: PistonVelocity) -> RecordingSignals:
    """The signals of one recording that the segmentation and the fits use.

    Parameters
    ----------
    rec : Recording
        The recording (SI units).
    params : PlantParameters
        Plant model (areas [m^2], mass [kg], gravity [m/s^2], stroke [m]).
    velocity : PistonVelocity
        Piston velocity estimate of the recording.

    Returns
    -------
    RecordingSignals
        Time [s], command [V], position [m], sample interval [s], driving force ``p1 A1 - p2 A2 - m g`` [N]
        and its noise std [N] (at least 1e-6 N), velocity, mass [kg], stroke [m].
    """
    F = driving_force(rec, params)
    return RecordingSignals(rec.source, rec.t, rec.u, rec.x_p, rec.dt, F, max(noise_std(F), 1e-6), velocity,
                            params["mass"], params["stroke"])


def momentum_friction(sig: RecordingSignals, i0: int, i1: int):
    """Mean friction over samples ``[i0, i1]`` by the momentum balance: (mean [N], noise se [N]).

    Parameters
    ----------
    sig : RecordingSignals
        The recording's signals.
    i0, i1 : int
        First and last sample.

    Returns
    -------
    tuple of float
        (mean friction [N], its noise standard error [N]).
    """
    i1 = min(i1, sig.t.size - 1)
    n = i1 - i0
    if n < 1:
        return float("nan"), float("nan")
    f = sig.force[i0:i1 + 1]
    integral = float(np.sum(0.5 * (f[1:] + f[:-1]))) * sig.dt
    T = n * sig.dt
    v = sig.velocity.v
    mean = (integral - sig.mass * (v[i1] - v[i0])) / T
    se = sig.force_noise / np.sqrt(n)
    return float(mean), float(se)


def _mm(x):
    return f"{x * 1e3:.3g} mm"


def _mms(v):
    return f"{v * 1e3:.3g} mm/s"


def speed_text(v) -> str:
    """A speed [m/s] for a reason text: mm/s below 1 m/s, m/s above.

    Parameters
    ----------
    v : float
        Speed [m/s].

    Returns
    -------
    str
        E.g. ``"2.5 mm/s"``.
    """
    return f"{v:.3g} m/s" if abs(v) >= 1.0 else _mms(v)


def periodic_motion(x, dt: float, quant_x: float = 0.0, f_min: float = 0.0):
    """The strongest periodic motion in a block of positions: its line in the periodogram of the residual
    about the block's quadratic (constant-acceleration) path.

    Steady sliding leaves white LVDT noise there, a flat periodogram; a limit cycle leaves a line (smeared
    over a band when its frequency drifts). The line is tested against the median periodogram level (robust
    to the line itself and to a misjudged noise level): significant when its highest ordinate exceeds
    ``ln(M / LINE_FALSE_ALARM)`` times the mean noise ordinate (``M`` frequencies: the largest of ``M``
    exponential ordinates exceeds that with probability ``LINE_FALSE_ALARM``), and its amplitude exceeds the
    quantisation error ``quant_x/sqrt(12)`` (a quantised slow ramp is a sawtooth at ``|v|/quant_x``). Its band
    is the run of neighbouring ordinates above ``LINE_EDGE`` times the noise level; the velocity it carries is
    ``sqrt(sum (2 pi f)^2 2 (P - level)/n^2)`` over the band (Parseval).

    Parameters
    ----------
    x : ndarray
        Measured positions of the block [m].
    dt : float
        Sample period [s].
    quant_x : float
        Quantisation step of the positions [m] (0: none).
    f_min : float
        Lowest frequency searched [Hz]: slower motion is resolved by the velocity estimate and judged by the
        block's velocity tests instead.

    Returns
    -------
    PeriodicMotion
    """
    n = x.size
    if n < 16:
        return PeriodicMotion(False, float("nan"), float("nan"), float("nan"), 0.0, 0.0, 0.0)
    t = np.arange(n) * dt
    r = x - np.polyval(np.polyfit(t, x, 2), t)
    P = np.abs(np.fft.rfft(r)[1:(n - 1) // 2 + 1]) ** 2     # one-sided, without DC and Nyquist
    f = np.arange(1, P.size + 1) / (n * dt)
    keep = f >= f_min
    if np.sum(keep) < 16:
        return PeriodicMotion(False, float("nan"), float("nan"), float("nan"), 0.0, 0.0, 0.0)
    P, f = P[keep], f[keep]
    level = max(float(np.median(P)) / np.log(2.0), 1e-300)  # mean of exponential ordinates from their median
    k = int(np.argmax(P))
    lo, hi = k, k
    while lo > 0 and P[lo - 1] > LINE_EDGE * level:
        lo -= 1
    while hi < P.size - 1 and P[hi + 1] > LINE_EDGE * level:
        hi += 1
    excess = 2.0 * np.clip(P[lo:hi + 1] - level, 0.0, None) / n ** 2   # variance per ordinate (Parseval)
    x_rms = float(np.sqrt(np.sum(excess)))
    v_rms = float(np.sqrt(np.sum((2.0 * np.pi * f[lo:hi + 1]) ** 2 * excess)))
    ratio = float(P[k]) / level
    significant = ratio > np.log(P.size / LINE_FALSE_ALARM) and x_rms > quant_x / np.sqrt(12.0)
    return PeriodicMotion(bool(significant), float(f[k]), float(f[lo]), float(f[hi]), x_rms, v_rms, ratio)


@dataclass
class PeriodicMotion:
    """Result of :func:`periodic_motion`: ``significant``; ``frequency`` of the highest ordinate and the band
    ``f_low .. f_high`` [Hz]; ``position_rms`` [m] and ``velocity_rms`` [m/s] of the band; ``ratio`` of the
    highest ordinate to the mean noise ordinate."""

    significant: bool
    frequency: float
    f_low: float
    f_high: float
    position_rms: float
    velocity_rms: float
    ratio: float


def _slip_bursts(v, vstd, dt, min_travel, x, noise_x):
    """Slips: runs of ``|v|`` far above the window's median that move the piston more than ``min_travel``,
    runs closer than ``SLIP_MERGE_S`` merged into one (a slip and its rebound). Returns ([(k0, k1, peak)], thr).

    ``peak`` is a lower bound of the slip's peak speed [m/s]: the fastest one-sample step of the positions
    ``x`` over the slip, less 3 noise stds of a step (``3 sqrt(2) noise_x``), divided by ``dt``. A slip of a
    few ms is not resolved at 1 kHz: the velocity estimate ``v`` there (the shortest ICI window, 7 samples)
    averages the peak away, and the true peak can only exceed the mean speed of any sample interval in it."""
    av = np.abs(v)
    med = float(np.median(av))
    thr = max(SLIP_FACTOR * med, med + 10.0 * float(np.median(vstd)))
    fast = av > thr
    runs = []
    k = 0
    n = fast.size
    gap = int(round(SLIP_MERGE_S / dt))
    while k < n:
        if fast[k]:
            j = k
            while j < n and fast[j]:
                j += 1
            if runs and k - runs[-1][1] <= gap:
                runs[-1][1] = j
            else:
                runs.append([k, j])
            k = j
        else:
            k += 1
    out = []
    step = np.abs(np.diff(x))
    for k0, k1 in runs:
        if float(np.sum(av[k0:k1])) * dt >= min_travel:
            fastest = float(np.max(step[max(k0 - 1, 0):min(k1, step.size)]))
            out.append((k0, k1, max(fastest - 3.0 * np.sqrt(2.0) * noise_x, 0.0) / dt))
    return out, thr


def classify_recording(sig: RecordingSignals, scales: BristleScales, min_window_s: float = 0.05):
    """Label every constant-command window of one recording (module doc); returns [FrictionSegment].

    Parameters
    ----------
    sig : RecordingSignals
        The recording's signals.
    scales : BristleScales
        Length scales of the current friction estimate.
    min_window_s : float, optional
        Shortest window [s].

    Returns
    -------
    list of FrictionSegment
        The labelled segments.
    """
    dt = sig.dt
    n = sig.t.size
    v = sig.velocity.v
    segs: list[FrictionSegment] = []

    def seg(label, reason, i0, i1, u, travel, **kw):
        i1c = min(i1, n - 1)
        if i1c <= i0:
            return
        F, se = momentum_friction(sig, i0, i1c)
        vel = float(np.sum(0.5 * (v[i0 + 1:i1c + 1] + v[i0:i1c])) * dt / ((i1c - i0) * dt))
        segs.append(FrictionSegment(sig.source, label, reason, i0, i1c, float(sig.t[i0]), float(sig.t[i1c]), float(u),
                                    vel, F, se, float(travel), **kw))

    inside = (sig.x > END_MARGIN_M) & (sig.x < sig.stroke - END_MARGIN_M)
    noise_travel = max(20.0 * sig.velocity.noise_x, 2e-5)
    for w0, w1 in constant_runs(sig.u, max(int(round(min_window_s / dt)), 3)):
        u0 = float(sig.u[w0])
        # cut the window at end-stop contact
        k = w0
        pieces = []
        while k < w1:
            if not inside[k]:
                j = k
                while j < w1 and not inside[j]:
                    j += 1
                seg("end stop", f"within {END_MARGIN_M * 1e3:g} mm of an end of the stroke (end-stop force, "
                    "not friction)", k, j, u0, 0.0)
                k = j
            else:
                j = k
                while j < w1 and inside[j]:
                    j += 1
                pieces.append((k, j))
                k = j
        for a, b in pieces:
            _classify_piece(sig, a, b, u0, scales, noise_travel, seg)
    segs.sort(key=lambda s: s.i0)
    return segs


def _classify_piece(sig, a, b, u0, scales, noise_travel, seg):
    d_ps = scales.presliding_distance
    dt = sig.dt
    v, vstd = sig.velocity.v[a:b], sig.velocity.v_std[a:b]
    if b - a < 3:
        return
    net = float(np.sum(v) * dt)
    if abs(net) < noise_travel and float(np.max(np.abs(np.cumsum(v) * dt))) < noise_travel:
        seg("at rest", f"travel {abs(net) * 1e6:.3g} um is within the position noise", a, b, u0, 0.0)
        return
    bursts, thr = _slip_bursts(v, vstd, dt, noise_travel, sig.x[a:b], sig.velocity.noise_x)
    first_slip = a + bursts[0][0] if bursts else b
    if first_slip > a:
        _classify_sliding(sig, a, first_slip, u0, scales, seg, before_slip=bool(bursts))
    if bursts:
        travel_between = [float(np.sum(np.abs(v[k1:k0b])) * dt) for (_, k1, _), (k0b, _, _) in zip(bursts, bursts[1:])]
        peak = max(p for _, _, p in bursts)
        vel_mean = float(np.mean(v[first_slip - a:]))
        dur = (b - first_slip) * dt
        reason = (f"{len(bursts)} slip(s) in {dur:.3g} s (|v| bursts above {_mms(thr)}; peak >= {speed_text(peak)}: "
                  f"the fastest {dt * 1e3:.3g} ms step of the position, {_mm(peak * dt)} less 3 noise stds, a lower "
                  f"bound, the slips are not resolved at {1 / dt:.4g} Hz) between phases of creep; "
                  f"mean velocity {_mms(vel_mean)}")
        if travel_between:
            reason += (f"; {_mm(float(np.median(travel_between)))} travelled between slips "
                       f"(pre-sliding distance {_mm(d_ps)})")
        seg("stick-slip", reason, first_slip, b, u0, float(np.sum(np.abs(v[first_slip - a:])) * dt),
            n_slips=len(bursts), peak_velocity=float(np.sign(vel_mean) * peak))


def _classify_sliding(sig, a, b, u0, scales, seg, before_slip: bool):
    """A stretch without slips: pre-sliding, transient and steady blocks."""
    dt = sig.dt
    v = sig.velocity.v
    vstd = sig.velocity.v_std
    d_ps = scales.presliding_distance
    travel = np.concatenate([[0.0], np.cumsum(np.abs(0.5 * (v[a + 1:b] + v[a:b - 1]))) * dt])  # from a
    need = PRESLIDING_MULTIPLE * d_ps
    total = float(travel[-1])
    vel = float(np.mean(v[a:b]))
    if total < need:
        rise = ""
        F0, _ = momentum_friction(sig, a, min(a + max(int(0.1 / dt), 2), b - 1))
        F1, _ = momentum_friction(sig, max(b - 1 - max(int(0.1 / dt), 2), a), b - 1)
        if np.isfinite(F0) and np.isfinite(F1):
            rise = f", friction {F0:.4g} -> {F1:.4g} N"
        what = "creeps" if not before_slip else "creeps, loading the bristles until the first slip;"
        seg("pre-sliding", f"{what} mean {_mms(vel)}: travelled {_mm(total)} < {PRESLIDING_MULTIPLE:g} x "
            f"pre-sliding distance (alpha0+alpha1)/sigma0 = {_mm(d_ps)}, bristles still deflecting{rise}",
            a, b, u0, total)
        return
    # travel needed at the local velocity (slow sliding relaxes over longer distances)
    n_avg = max(int(round(0.1 / dt)), 1)
    v_loc = np.convolve(np.abs(v[a:b]), np.ones(n_avg) / n_avg, mode="same")
    needed = np.array([scales.settling_travel(x) for x in v_loc[::n_avg]])
    needed = np.repeat(needed, n_avg)[:b - a]
    ok = travel[:b - a] >= needed
    k_ok = a + (int(np.argmax(ok)) if ok.any() else b - a)
    if k_ok > a:
        why = (f"travelled {_mm(float(needed[min(k_ok - a, b - a - 1)]))} (the settling travel: "
               f">= {PRESLIDING_MULTIPLE:g} x pre-sliding distance {_mm(d_ps)}, and ln(2 g/{FRICTION_GAP_N:g} N) "
               f"bristle relaxation lengths g(v)/sigma0 at this velocity) only ")
        if k_ok < b:
            seg("transient", "breakaway and acceleration: " + why + f"by t = {sig.t[k_ok] - sig.t[a]:.3g} s into "
                "the step", a, k_ok, u0, float(travel[k_ok - a]))
        else:
            seg("transient", f"sliding {_mms(vel)} but not settled: travelled {_mm(total)}, settling travel "
                f"{_mm(float(needed[-1]))} (>= {PRESLIDING_MULTIPLE:g} x pre-sliding distance {_mm(d_ps)} and "
                f"ln(2 g/{FRICTION_GAP_N:g} N) relaxation lengths g(v)/sigma0 at this velocity)", a, b, u0, total)
            return
    nb = int(round(BLOCK_S / dt))
    n_blocks = max((b - k_ok) // nb, 1 if b - k_ok >= nb // 2 else 0)
    if n_blocks == 0:
        seg("transient", f"only {(b - k_ok) * dt:.3g} s left after the pre-sliding travel, need {BLOCK_S:g} s "
            "of stationary sliding", k_ok, b, u0, total)
        return
    edges = [k_ok + i * nb for i in range(n_blocks)] + [b]
    run = None  # current run of equal labels: [label, i0, reasons, blocks]
    for i0, i1 in zip(edges[:-1], edges[1:]):
        vb = v[i0:i1]
        vm = float(np.mean(vb))
        vsd = float(np.std(vb))
        vnoise = float(np.median(vstd[i0:i1]))
        tb = sig.t[i0:i1] - sig.t[i0]
        T = float(tb[-1]) if tb.size > 1 else dt
        v_change = float(np.polyfit(tb, vb, 1)[0]) * T if tb.size > 2 else 0.0
        F, se = momentum_friction(sig, i0, i1 - 1)
        # friction trend over the block from the raw driving force (inertia is negligible when v is stationary)
        fb = sig.force[i0:i1]
        f_change = float(np.polyfit(tb, fb, 1)[0]) * T if tb.size > 2 else 0.0
        f_change_se = sig.force_noise * np.sqrt(12.0 / max(tb.size, 3))
        f_tol = max(FRICTION_TOLERANCE_N, 3.0 * f_change_se)
        v_tol = VELOCITY_TOLERANCE * abs(vm) + 2.0 * vnoise
        v_ok = vsd <= v_tol and abs(v_change) <= v_tol
        f_ok = abs(f_change) <= f_tol
        settled = float(travel[i0 - a]) >= scales.settling_travel(vm)
        hw = int(np.median(sig.velocity.half_width[i0:i1]))
        osc = periodic_motion(sig.x[i0:i1], dt, sig.velocity.quant_x, f_min=1.0 / ((2 * hw + 1) * dt))
        oscillating = osc.significant and osc.velocity_rms > VELOCITY_TOLERANCE * abs(vm)
        if v_ok and f_ok and settled and not oscillating:
            label = "steady"
            reason = (f"travelled {_mm(float(travel[i0 - a]))} since motion onset (> settling travel "
                      f"{_mm(scales.settling_travel(vm))}: {PRESLIDING_MULTIPLE:g} x pre-sliding distance "
                      f"{_mm(d_ps)}, bristle transient < {FRICTION_GAP_N:g} N); velocity {_mms(vm)} within "
                      f"{100 * vsd / abs(vm):.2g} %, friction changes {f_change:+.2g} N over the block")
        elif not settled:
            label = "transient"
            reason = (f"not settled: travelled {_mm(float(travel[i0 - a]))} < settling travel "
                      f"{_mm(scales.settling_travel(vm))} at {_mms(vm)}")
        elif oscillating:
            label = "oscillating"
            reason = (f"oscillating (limit cycle): periodic motion at {osc.frequency:.3g} Hz (band {osc.f_low:.3g}-"
                      f"{osc.f_high:.3g} Hz, {osc.position_rms * 1e6:.2g} um rms, line {osc.ratio:.3g} x the noise "
                      f"level) in the position is {_mms(osc.velocity_rms)} rms of velocity, "
                      f"{100 * osc.velocity_rms / abs(vm):.2g} % of the mean {_mms(vm)} (allowed "
                      f"{100 * VELOCITY_TOLERANCE:g} %), which the {2 * hw + 1}-sample velocity window averages out: "
                      "not a point of the static map")
        else:
            label = "transient"
            reason = (f"not stationary: velocity varies {100 * max(vsd, abs(v_change)) / max(abs(vm), 1e-12):.2g} % "
                      f"(allowed {100 * VELOCITY_TOLERANCE:g} %), friction changes {f_change:+.2g} N over "
                      f"{T:.2g} s (allowed {f_tol:.2g} N)")
        block = [float(sig.t[i0]), float(sig.t[i1 - 1]), vm, F, se]
        if run is not None and run[0] == label:
            run[2].append(reason)
            run[3].append(block)
            run[4] = i1
        else:
            if run is not None:
                _emit_run(run, sig, u0, travel, a, seg)
            run = [label, i0, [reason], [block], i1]
    _emit_run(run, sig, u0, travel, a, seg)


def _emit_run(run, sig, u0, travel, a, seg):
    label, i0, reasons, blocks, i1 = run
    reason = reasons[0] if len(reasons) == 1 else f"{len(reasons)} blocks of {BLOCK_S:g} s; first: {reasons[0]}"
    seg(label, reason, i0, i1, u0, float(travel[min(i1, a + travel.size - 1) - a]),
        blocks=blocks if label == "steady" else [])
