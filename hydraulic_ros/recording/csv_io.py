"""Recording CSV files: the :class:`Recording` container, reading, validation, writing.

Format (design: docs/guide/recordings.md, "Recording (CSV)"): one header
line, one row per sample, comma separated, SI units, uniform sampling. Columns
``t, u, x_v, x_p, p1, p2`` are required, ``x_ref`` and ``p_s`` optional; other
columns are ignored. Lines starting with ``#`` before the header are skipped.

Every problem raises :class:`RecordingError` with a one-line message naming
the file and, where it applies, the column and row (row 1 = first data row;
the file line number is given too).
"""
from __future__ import annotations

import difflib
import gzip
import math
import zlib
import os
import tempfile
from dataclasses import dataclass, field

import numpy as np

from . import units
from ..exceptions import RecordingError  # noqa: F401 - re-exported

REQUIRED_COLUMNS = ("t", "u", "x_v", "x_p", "p1", "p2")
OPTIONAL_COLUMNS = ("x_ref", "p_s")
ALL_COLUMNS = REQUIRED_COLUMNS + OPTIONAL_COLUMNS
MIN_SAMPLES = 3
SAMPLING_TOLERANCE = 0.01  # relative deviation of a step from the median step
MAX_INTERPOLATED_GAP = 5  # lost samples in a row that regularise_sampling interpolates; longer gaps split


@dataclass
class Recording:
    """One recording in SI units (design: docs/guide/recordings.md).

    ``t`` s, ``u`` V, ``x_v`` V, ``x_p`` m, ``p1``/``p2`` Pa gauge; ``x_ref`` m and
    ``p_s`` Pa are ``None`` when not recorded. ``source`` is the file it came from.
    """

    t: np.ndarray
    u: np.ndarray
    x_v: np.ndarray
    x_p: np.ndarray
    p1: np.ndarray
    p2: np.ndarray
    x_ref: np.ndarray | None = None
    p_s: np.ndarray | None = None
    source: str = field(default="")
    warnings: list = field(default_factory=list, compare=False, repr=False)
    sampling: dict = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self):
        n = None
        for name in ALL_COLUMNS:
            v = getattr(self, name)
            if v is None:
                continue
            a = np.asarray(v, dtype=float).reshape(-1) if np.ndim(v) <= 1 else None
            if a is None:
                raise RecordingError(f"column '{name}' of {self.source or 'recording'} must be one-dimensional")
            if n is None:
                n = a.size
            elif a.size != n:
                raise RecordingError(
                    f"column '{name}' of {self.source or 'recording'} has {a.size} samples, 't' has {n}")
            object.__setattr__(self, name, a)
        self.source = str(self.source)

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.t.size)

    @property
    def dt(self) -> float:
        """Median sample step, s (nan with fewer than 2 samples)."""
        return float(np.median(np.diff(self.t))) if self.t.size > 1 else float("nan")

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]``, s."""
        return float(self.t[-1] - self.t[0]) if self.t.size else 0.0

    @property
    def columns(self) -> tuple[str, ...]:
        """Column names present, in file order."""
        return tuple(c for c in ALL_COLUMNS if getattr(self, c) is not None)

    def to_columns(self) -> dict[str, np.ndarray]:
        """``{name: array}`` for the columns present, in file order."""
        return {c: getattr(self, c) for c in self.columns}

    def slice(self, t_start: float | None = None, t_end: float | None = None) -> "Recording":
        """Samples with ``t_start <= t <= t_end`` (either bound may be None), as a new Recording."""
        mask = np.ones(self.n, dtype=bool)
        if t_start is not None:
            mask &= self.t >= t_start
        if t_end is not None:
            mask &= self.t <= t_end
        cols = {c: v[mask].copy() for c, v in self.to_columns().items()}
        return Recording(**cols, source=self.source, warnings=list(self.warnings), sampling=dict(self.sampling))


# ----------------------------------------------------------------------------- reading

def regularise_sampling(rec: Recording, max_gap: int = MAX_INTERPOLATED_GAP, dt: float | None = None) -> Recording:
    """The recording on a uniform time grid (a live graph's stamps jitter and it loses samples).

    The grid's step and phase are fitted to the stamps (or ``dt`` given); every sample goes to the
    grid instant nearest its stamp, so a stamp may jitter by up to half a step (more is refused:
    samples would swap). A sample keeps its values: a data acquisition samples on its own clock and
    the stamp is late by a varying amount (interpolating values by jittered stamps would move a
    fast signal, a spool at 1000 V/s, by its slope times the jitter). A lost sample (an empty grid
    instant) is interpolated linearly from its neighbours, the valve command ``u`` (a held command)
    held; up to ``max_gap`` lost samples in a row are interpolated and counted, a longer gap splits
    the recording and the longest piece is kept (warning).
    ``Recording.sampling`` of the result says what was done: ``dt_s``, ``jitter_rms_s``,
    ``jitter_max_s``, ``lost_samples`` (interpolated), ``interpolated_gaps``, ``long_gaps``
    (``[t_before, t_after, lost]``), ``pieces`` and ``kept_piece`` (``[t_start, t_end]``).

    Parameters
    ----------
    rec : Recording
        The recording (SI units).
    max_gap : int, optional
        Longest run of lost samples that is interpolated [samples].
    dt : float, optional
        Grid step [s] (None: fitted to the stamps).

    Returns
    -------
    Recording
        A new recording on the grid.

    Raises
    ------
    RecordingError
        If there are too few samples, the step is not > 0, or a stamp jitters by more than half a step.
    """
    src = rec.source or "recording"
    t = rec.t
    if rec.n < MIN_SAMPLES:
        raise RecordingError(f"too few samples in {src}: {rec.n}, need at least {MIN_SAMPLES}")
    if dt is not None:
        step = float(dt)
    else:  # median over spans of m steps: jitter enters divided by m, a lost sample only m spans
        m = max(1, min(8, rec.n // 4))
        step = float(np.median(t[m:] - t[:-m])) / m
    if not step > 0.0:
        raise RecordingError(f"time step of {src} is {step:g} s, must be > 0")
    origin = t[0]
    n_fit = min(rec.n, 32)
    while True:  # grid index of each stamp on a growing prefix, then the grid's phase (and step) refitted
        k = np.rint((t[:n_fit] - origin) / step)
        if dt is None and k[-1] > k[0]:
            step = float(np.polyfit(k, t[:n_fit], 1)[0])
        origin = float(np.median(t[:n_fit] - k * step))
        if n_fit == rec.n:
            break
        n_fit = min(rec.n, 2 * n_fit)
    k = np.rint((t - origin) / step).astype(np.int64)
    dk = np.diff(k)
    if np.any(dk < 1):
        i = int(np.flatnonzero(dk < 1)[0]) + 1
        raise RecordingError(
            f"timestamp jitter in {src} at {_where(rec, i)} exceeds half the sample step ({step:g} s): "
            f"t = {t[i]:.9g} s after {t[i - 1]:.9g} s")
    jitter = t - (origin + k * step)
    lost = dk - 1
    long_at = np.flatnonzero(lost > max_gap)
    bounds = np.concatenate([[0], long_at + 1, [rec.n]])
    pieces = [(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]
    a, b = max(pieces, key=lambda ab: k[ab[1] - 1] - k[ab[0]])
    grid_k = np.arange(k[a], k[b - 1] + 1)
    tg = origin + grid_k * step
    ks = k[a:b]
    cols = {}
    for name, v in rec.to_columns().items():
        if name == "t":
            continue
        if name == "u":  # a held command: the last one sent
            j = np.searchsorted(ks, grid_k, side="right") - 1
            cols[name] = v[a:b][j]
        else:
            cols[name] = np.interp(grid_k, ks, v[a:b])
    in_piece = lost[a:b - 1]
    short = in_piece[(in_piece > 0)]
    info = {"dt_s": step, "jitter_rms_s": float(np.sqrt(np.mean(jitter ** 2))),
            "jitter_max_s": float(np.abs(jitter).max()), "lost_samples": int(short.sum()),
            "interpolated_gaps": int(short.size),
            "long_gaps": [[float(t[i]), float(t[i + 1]), int(lost[i])] for i in long_at],
            "pieces": [[float(t[p]), float(t[q - 1])] for p, q in pieces],
            "kept_piece": [float(tg[0]), float(tg[-1])]}
    warnings = list(rec.warnings)
    if short.size:
        warnings.append(f"{src}: interpolated {int(short.sum())} lost samples in {short.size} gaps "
                        f"(at most {max_gap} in a row)")
    if long_at.size:
        warnings.append(f"{src}: {long_at.size} gaps longer than {max_gap} samples split the recording into "
                        f"{len(pieces)} pieces; kept the longest, {tg[0]:.6g}-{tg[-1]:.6g} s")
    out = Recording(t=tg, **cols, source=rec.source, warnings=warnings, sampling=info)
    return out


GZIP_MAGIC = b"\x1f\x8b"


def _gunzip(raw: bytes, path: str, warnings: list | None) -> bytes:
    """Decompress a gzip file; a stream cut short yields what was written before the cut."""
    try:
        return gzip.decompress(raw)
    except (EOFError, gzip.BadGzipFile, zlib.error) as exc:
        d = zlib.decompressobj(16 + zlib.MAX_WBITS)
        try:
            data = d.decompress(raw)
        except zlib.error:
            raise RecordingError(f"recording file {path} is not a valid gzip file ({exc})") from None
        if warnings is not None:
            warnings.append(f"{path}: the gzip stream ends early (file cut short?); read the "
                            f"{len(data)} bytes before the cut")
        return data


def _read_text(path: str, what: str = "recording", warnings: list | None = None) -> str:
    if not os.path.exists(path):
        raise RecordingError(f"{what} file not found: {path}")
    if os.path.isdir(path):
        raise RecordingError(f"{what} path is a directory, expected a CSV file: {path}")
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except OSError as exc:
        raise RecordingError(f"cannot read {what} file {path}: {exc.strerror or exc}") from None
    if raw[:2] == GZIP_MAGIC:
        raw = _gunzip(raw, path, warnings)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        if exc.start >= len(raw) - 3 and warnings is not None:  # a multi-byte character cut by the crash
            return raw[:exc.start].decode("utf-8")
        raise RecordingError(f"{what} file {path} is not a text CSV file (byte {exc.start} is not UTF-8)") from None


def _split_table(text: str, path: str, what: str):
    """(header names, header line number, [(line number, cells)]) skipping '#' and blank lines."""
    header = None
    header_line = 0
    rows = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        cells = [c.strip() for c in s.split(",")]
        if header is None:
            header = cells
            header_line = lineno
        else:
            rows.append((lineno, cells))
    if header is None:
        raise RecordingError(f"{what} file {path} is empty (no header line)")
    return header, header_line, rows


def find_columns(header, wanted_required, wanted_optional, path: str) -> dict[str, int]:
    """Map column names to header indices; one-line error for a missing or duplicated one.

    A missing column's message suggests a close unused header name (difflib),
    e.g. ``column 'x_p' missing in rec.csv (found 'xp'; did you mean it?)``.

    Parameters
    ----------
    header : sequence of str
        Header cells.
    wanted_required, wanted_optional : sequence of str
        Column names that must and may be present.
    path : str
        File name for the messages.

    Returns
    -------
    dict of str to int
        Column name -> index of the columns found.

    Raises
    ------
    RecordingError
        For a missing required or a duplicated column.
    """
    index: dict[str, int] = {}
    for i, name in enumerate(header):
        if name in index and name in (*wanted_required, *wanted_optional):
            raise RecordingError(f"column '{name}' appears twice in {path} (header columns {index[name] + 1} and {i + 1})")
        index.setdefault(name, i)
    known = set(wanted_required) | set(wanted_optional)
    unused = [h for h in header if h not in known]
    for name in wanted_required:
        if name not in index:
            close = difflib.get_close_matches(name, unused, n=1, cutoff=0.5)
            if not close:  # case or separator differences: 'X_P', 'x-p'
                norm = {h.lower().replace("-", "_").replace(" ", ""): h for h in unused}
                if name in norm:
                    close = [norm[name]]
            hint = f" (found '{close[0]}'; did you mean it?)" if close else \
                f" (header has: {', '.join(header) if header else 'nothing'})"
            raise RecordingError(f"column '{name}' missing in {path}{hint}")
    return {name: index[name] for name in (*wanted_required, *wanted_optional) if name in index}


def _is_partial_last_row(cells, cols, need, complete_line: bool) -> bool:
    """True when the last row of a table is a line cut short (no newline, too few cells, no number)."""
    if not complete_line or len(cells) < need:
        return True
    try:
        for i in cols.values():
            float(cells[i])
    except ValueError:
        return True
    return False


def parse_table(path: str, required, optional=(), what: str = "recording",
                warnings: list | None = None) -> tuple[dict[str, np.ndarray], int]:
    """Read a CSV table's named columns as float arrays; one-line errors. Returns (columns, header line).

    With a ``warnings`` list, a partial last line (a recording cut short) is dropped and a warning
    appended; without one it is an error like any other bad row.

    Parameters
    ----------
    path : str
        CSV file (optionally gzip-compressed).
    required, optional : sequence of str
        Column names that must and may be present.
    what : str, optional
        What the file is, for the messages (``"recording"``, ``"Bode"``).
    warnings : list, optional
        Collects warnings (and allows dropping a partial last line).

    Returns
    -------
    tuple
        (column name -> float array in the file's units, header line number).

    Raises
    ------
    RecordingError
        One line naming the file, row, line and column of the problem.
    """
    text = _read_text(path, what, warnings)
    header, header_line, rows = _split_table(text, path, what)
    cols = find_columns(header, required, optional, path)
    need = max(cols.values()) + 1
    if rows and warnings is not None:
        lineno, cells = rows[-1]
        if _is_partial_last_row(cells, cols, need, text.endswith(("\n", "\r"))):
            rows = rows[:-1]
            warnings.append(f"{path}: dropped the partial last line {lineno} (file cut short?)")
    if not rows:
        raise RecordingError(f"{what} file {path} has a header but no data rows")
    data = {name: np.empty(len(rows)) for name in cols}
    for r, (lineno, cells) in enumerate(rows, start=1):
        if len(cells) < need:
            missing = [n for n, i in cols.items() if i >= len(cells)][0]
            raise RecordingError(
                f"row {r} (line {lineno}) of {path} has {len(cells)} cells, column '{missing}' is missing there")
        for name, i in cols.items():
            cell = cells[i]
            try:
                data[name][r - 1] = float(cell)
            except ValueError:
                raise RecordingError(
                    f"non-numeric value {cell!r} in column '{name}', row {r} (line {lineno}) of {path}") from None
    return data, header_line


def parse_recording_csv(path: str) -> Recording:
    """Read a recording CSV file without validating it (:func:`validate_recording` checks it).

    Parameters
    ----------
    path : str
        CSV file (optionally gzip-compressed); SI columns ``t`` [s], ``u`` [V], ``x_v`` [V], ``x_p`` [m],
        ``p1``, ``p2`` [Pa gauge], optional ``x_ref`` [m], ``p_s`` [Pa].

    Returns
    -------
    Recording
        The columns as arrays, ``source`` = ``path``; a dropped partial last line is named in ``warnings``.

    Raises
    ------
    RecordingError
        One line naming the file, column and row of a missing column, a short row or a non-numeric cell.
    """
    warnings: list[str] = []
    data, header_line = parse_table(path, REQUIRED_COLUMNS, OPTIONAL_COLUMNS, warnings=warnings)
    rec = Recording(**data, source=path, warnings=warnings)
    rec._header_line = header_line  # for line numbers in validation messages
    return rec


# ----------------------------------------------------------------------------- validation

def _where(rec: Recording, i: int) -> str:
    """'row k (line L)' for a CSV, 'sample k (t = ...)' otherwise; i is 0-based."""
    hl = getattr(rec, "_header_line", None)
    if hl is not None:
        return f"row {i + 1} (line {hl + 1 + i})"
    return f"sample {i + 1} (t = {rec.t[i]:.9g} s)"


def validate_recording(rec: Recording, min_duration_s: float = 0.0, *, stroke: float = units.DEFAULT_STROKE,
                       check_sampling: bool = True, check_units: bool = True,
                       tolerance: float = SAMPLING_TOLERANCE) -> None:
    """Raise :class:`RecordingError` (one line) if ``rec`` is unusable.

    Checks, in order: finite values, strictly increasing time, enough samples,
    uniform sampling (every step within ``tolerance`` of the median step),
    ``min_duration_s``, and plainly wrong units (see :mod:`.units`).

    Parameters
    ----------
    rec : Recording
        The recording (SI units).
    min_duration_s : float, optional
        Shortest accepted duration [s].
    stroke : float, optional
        Cylinder stroke [m], for the position unit check.
    check_sampling, check_units : bool, optional
        Run the uniform-sampling and the unit checks.
    tolerance : float, optional
        Allowed relative deviation of a time step from the median step [1].

    Raises
    ------
    RecordingError
        For the first failed check.
    """
    src = rec.source or "recording"
    for name, v in rec.to_columns().items():
        bad = np.flatnonzero(~np.isfinite(v))
        if bad.size:
            i = int(bad[0])
            raise RecordingError(
                f"{'NaN' if math.isnan(v[i]) else 'infinite value'} in column '{name}', {_where(rec, i)} of {src}"
                + (f" ({bad.size} such rows)" if bad.size > 1 else ""))
    n = rec.n
    if n >= 2:
        steps = np.diff(rec.t)
        bad = np.flatnonzero(steps <= 0.0)
        if bad.size:
            i = int(bad[0]) + 1
            raise RecordingError(
                f"time not strictly increasing in {src} at {_where(rec, i)}: t = {rec.t[i]:.9g} s after {rec.t[i - 1]:.9g} s")
    if n < MIN_SAMPLES:
        raise RecordingError(f"too few samples in {src}: {n}, need at least {MIN_SAMPLES}")
    if check_sampling:
        steps = np.diff(rec.t)
        med = float(np.median(steps))
        bad = np.flatnonzero(np.abs(steps - med) > tolerance * med)
        if bad.size:
            i = int(bad[0]) + 1
            kind = "gap" if steps[i - 1] > med else "short step"
            raise RecordingError(
                f"uneven sampling in {src} at {_where(rec, i)}: step {steps[i - 1]:.6g} s, median {med:.6g} s "
                f"({kind}, more than {tolerance * 100:g} % off; {bad.size} such steps)")
    if rec.duration < min_duration_s:
        raise RecordingError(
            f"recording {src} is too short: {rec.duration:.6g} s of data, need at least {min_duration_s:g} s")
    if check_units:
        problems = [
            units.pressure_unit_problem("p1", rec.p1, rec.p2),
            units.pressure_unit_problem("p2", rec.p2, rec.p1),
            units.pressure_unit_problem("p_s", rec.p_s) if rec.p_s is not None else None,
            units.position_unit_problem("x_p", rec.x_p, stroke),
            units.position_unit_problem("x_ref", rec.x_ref, stroke) if rec.x_ref is not None else None,
            units.voltage_unit_problem("x_v", rec.x_v),
            units.voltage_unit_problem("u", rec.u),
        ]
        for p in problems:
            if p:
                raise RecordingError(f"{p} in {src}")


# ----------------------------------------------------------------------------- writing

def atomic_write_text(path: str, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file in the same folder and os.replace.

    Parameters
    ----------
    path : str or os.PathLike
        Target file.
    text : str
        Its content (UTF-8).
    """
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=folder, prefix="." + os.path.basename(path) + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def recording_csv_text(rec: Recording) -> str:
    """The CSV text of ``rec``: header ``t,u,x_v,x_p,p1,p2[,x_ref][,p_s]``, shortest round-trip floats.

    Parameters
    ----------
    rec : Recording
        The recording (SI units).

    Returns
    -------
    str
        The CSV text (SI units).
    """
    cols = rec.to_columns()
    lists = [v.tolist() for v in cols.values()]
    lines = [",".join(cols)]
    lines.extend(",".join(map(repr, row)) for row in zip(*lists))
    return "\n".join(lines) + "\n"


def write_recording_csv(rec: Recording, path) -> None:
    """Write ``rec`` as a recording CSV atomically (tmp file + os.replace), full float precision.

    Parameters
    ----------
    rec : Recording
        The recording (SI units).
    path : str or os.PathLike
        Target file.
    """
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise RecordingError(f"cannot write {path}: folder {folder} does not exist")
    atomic_write_text(path, recording_csv_text(rec))
