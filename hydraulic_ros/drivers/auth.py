"""Authentication of the DAQ link: the key file, the per-datagram MAC, the replay window, freshness.

Protocol version 2 (``docs/design/udp_protocol.md``) carries in every datagram a 64-bit sequence number,
an *echo* (the newest sequence number the sender accepted from its peer) and a 16-byte keyed
BLAKE2b MAC (``hashlib.blake2b(key=...)``, a MAC by construction: no HMAC wrapper needed) over all
the bytes before it. A receiver (:class:`LinkGuard`) uses a datagram only if

1. its MAC verifies with the shared key (else: *forged*; a version-1 datagram without a MAC:
   *unsigned*),
2. its sequence number is newer than every one accepted before (one seen before: *replayed*; an
   older one inside the 64-wide window that was never seen: *out of order*, dropped as stale; older
   than the window: *too old*, replayed or reordered beyond the window),
3. its echo is one of the receiver's own last :data:`ECHO_WINDOW` sequence numbers (else
   *unconfirmed*: a datagram of another session, e.g. an old command replayed to a device that has
   restarted). The first datagrams of a session are unconfirmed until the peer has echoed one of
   ours: one round trip.

Sequence numbers start at the sender's wall clock in microseconds (:func:`initial_sequence`), so a
restarted sender continues above its old session as long as it sends fewer than 10^6 datagrams per
second. Nothing here touches a socket or a clock (the caller passes ``start``).
"""
from __future__ import annotations

import hashlib
import hmac
import os
import stat
import time

from ..exceptions import AuthenticationError

TAG_SIZE = 16  # bytes of the MAC at the end of every version-2 datagram
KEY_MIN_BYTES = 16
KEY_MAX_BYTES = 64  # BLAKE2b's key limit
REPLAY_WINDOW = 64  # sequence numbers below the newest that are told apart (seen / never seen)
ECHO_WINDOW = 4096  # a peer's echo must be one of our last this many sequence numbers
KEY_FILE_ENV = "HYDRAULIC_ROS_DAQ_KEY"
_U64 = 0xFFFFFFFFFFFFFFFF

# refusal kinds (the counters of DriverStats / the emulator's status)
FORGED = "forged"
UNSIGNED = "unsigned"
REPLAYED = "replayed"
TOO_OLD = "too_old"
OUT_OF_ORDER = "out_of_order"
UNCONFIRMED = "unconfirmed"
REFUSALS = (FORGED, UNSIGNED, REPLAYED, TOO_OLD, UNCONFIRMED)


def default_key_path() -> str:
    """``$HYDRAULIC_ROS_DAQ_KEY``, else ``$XDG_CONFIG_HOME/hydraulic_ros/daq.key`` (XDG default
    ``~/.config``): where the bridge and the emulator look when no key file is given."""
    env = os.environ.get(KEY_FILE_ENV, "").strip()
    if env:
        return env
    base = os.environ.get("XDG_CONFIG_HOME", "").strip() or os.path.join(os.path.expanduser("~"), ".config")
    return os.path.join(base, "hydraulic_ros", "daq.key")


def load_key(path: str | None = None) -> bytes:
    """The shared key from ``path`` (None or empty: :func:`default_key_path`).

    The file holds the key as hexadecimal text (16..64 bytes, i.e. 32..128 hex digits; what
    :func:`generate_key_file` writes). Raises :class:`~hydraulic_ros.exceptions.AuthenticationError`
    (one line naming the file) if it is missing, readable or writable by group or others (mode
    ``& 0o077``: chmod 600 it), or not such a key.

    Parameters
    ----------
    path : str, optional
        Key file (``~`` expanded).

    Returns
    -------
    bytes
        The key.

    Raises
    ------
    AuthenticationError
        As above.
    """
    path = os.path.expanduser(path or default_key_path())
    try:
        st = os.stat(path)
    except OSError as exc:
        raise AuthenticationError(f"DAQ key file {path}: {exc.strerror} (create one with "
                                  f"`device_emulator --make-key {path}`)") from None
    if st.st_mode & 0o077:
        raise AuthenticationError(f"DAQ key file {path} is accessible by group or others (mode "
                                  f"{stat.S_IMODE(st.st_mode):04o}): chmod 600 {path}")
    try:
        text = open(path, encoding="ascii").read().strip()
        key = bytes.fromhex(text)
    except (OSError, UnicodeDecodeError, ValueError):
        raise AuthenticationError(f"DAQ key file {path} does not hold a hexadecimal key") from None
    if not KEY_MIN_BYTES <= len(key) <= KEY_MAX_BYTES:
        raise AuthenticationError(f"DAQ key file {path}: key of {len(key)} bytes, allowed "
                                  f"{KEY_MIN_BYTES}..{KEY_MAX_BYTES}")
    return key


def generate_key_file(path: str | None = None, nbytes: int = 32) -> str:
    """Write a new random key (``nbytes`` bytes, hex) to ``path`` (None: :func:`default_key_path`)
    with mode 0600, creating its folder; refuses to overwrite an existing file. Returns the path.

    Parameters
    ----------
    path : str, optional
        Key file to create (``~`` expanded).
    nbytes : int, optional
        Key length [bytes], 16..64.

    Returns
    -------
    str
        The path written.

    Raises
    ------
    AuthenticationError
        If the file exists already.
    """
    path = os.path.expanduser(path or default_key_path())
    folder = os.path.dirname(path)
    if folder:
        os.makedirs(folder, mode=0o700, exist_ok=True)
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        raise AuthenticationError(f"DAQ key file {path} exists already (not overwritten)") from None
    with os.fdopen(fd, "w", encoding="ascii") as fh:
        fh.write(os.urandom(nbytes).hex() + "\n")
    return path


def initial_sequence(now_ns: int | None = None) -> int:
    """The first sequence number of a new session: the wall clock in microseconds.

    Parameters
    ----------
    now_ns : int, optional
        Wall-clock time [ns] (None: ``time.time_ns()``).

    Returns
    -------
    int
        Sequence number [us], as uint64.
    """
    return (time.time_ns() if now_ns is None else int(now_ns)) // 1000 & _U64


class Authenticator:
    """Keyed BLAKE2b MAC of :data:`TAG_SIZE` bytes: :meth:`sign` appends it, :meth:`verify` checks
    and strips it (constant-time comparison)."""

    def __init__(self, key: bytes):
        if not KEY_MIN_BYTES <= len(key) <= KEY_MAX_BYTES:
            raise AuthenticationError(f"key of {len(key)} bytes, allowed {KEY_MIN_BYTES}..{KEY_MAX_BYTES}")
        self._key = bytes(key)

    def tag(self, body: bytes) -> bytes:
        """The MAC of ``body`` (16 bytes)."""
        return hashlib.blake2b(body, key=self._key, digest_size=TAG_SIZE).digest()

    def sign(self, body: bytes) -> bytes:
        """``body`` followed by its MAC."""
        return body + self.tag(body)

    def verify(self, data: bytes) -> bytes:
        """The body of ``data`` if its trailing MAC verifies; raises AuthenticationError (kind
        ``forged``) otherwise."""
        if len(data) <= TAG_SIZE:
            raise AuthenticationError("datagram too short for a MAC", kind=FORGED)
        body, tag = data[:-TAG_SIZE], data[-TAG_SIZE:]
        if not hmac.compare_digest(self.tag(body), tag):
            raise AuthenticationError("MAC does not verify (wrong key or altered datagram)", kind=FORGED)
        return body


class LinkGuard:
    """One end of an authenticated link: its own sequence numbers, the peer's replay window and the
    freshness check of the peer's echo (module docstring).

    ``start``: the first own sequence number (:func:`initial_sequence`). :meth:`next_seq` numbers
    each datagram sent; :meth:`accept` judges a received (MAC-verified) ``(seq, echo)`` and returns
    True when the datagram may be used, raising AuthenticationError with the refusal's ``kind``
    otherwise (``out_of_order`` is not an attack: a genuine datagram that came late, dropped).
    """

    def __init__(self, start: int, window: int = REPLAY_WINDOW, echo_window: int = ECHO_WINDOW):
        self._tx = int(start) & _U64
        self._tx_first = self._tx
        self.window = int(window)
        self.echo_window = int(echo_window)
        self.peer_newest: int | None = None  # newest accepted peer sequence number (what we echo)
        self._seen = 0  # bit i: peer_newest - i was accepted

    def next_seq(self) -> int:
        """The sequence number for the next datagram we send."""
        self._tx = (self._tx + 1) & _U64
        return self._tx

    @property
    def echo(self) -> int:
        """What our next datagram echoes (0 before the peer's first datagram)."""
        return self.peer_newest or 0

    def fresh(self, echo: int) -> bool:
        """True when ``echo`` is one of our own last :attr:`echo_window` sequence numbers."""
        return self._tx_first < echo <= self._tx and self._tx - echo < self.echo_window

    def accept(self, seq: int, echo: int) -> bool:
        """Judge the peer's datagram ``seq`` (replay window), then its ``echo`` (freshness). The
        window is updated for a datagram that passes the MAC and is new, even when its echo is not
        fresh yet (the peer learns our numbers from our next datagram: the start-up round trip)."""
        newest = self.peer_newest
        if newest is not None and seq <= newest:
            back = newest - seq
            if back >= self.window:
                raise AuthenticationError(f"sequence {seq} is {back} behind the newest {newest}, beyond the "
                                          f"{self.window}-wide replay window", kind=TOO_OLD)
            if self._seen >> back & 1:
                raise AuthenticationError(f"sequence {seq} was seen before (replayed)", kind=REPLAYED)
            self._seen |= 1 << back
            raise AuthenticationError(f"sequence {seq} came after {newest} (late, dropped)", kind=OUT_OF_ORDER)
        shift = self.window if newest is None else min(self.window, seq - newest)
        self._seen = ((self._seen << shift) | 1) & ((1 << self.window) - 1)
        self.peer_newest = seq
        if not self.fresh(echo):
            raise AuthenticationError(f"echo {echo} is not one of our recent sequence numbers (another "
                                      "session's datagram, or the start-up round trip)", kind=UNCONFIRMED)
        return True


def measure_cost(n: int = 20000, channels: int = 5) -> dict:
    """Wall time per datagram of the authentication (``hydraulic-bench daq-auth``): signing a sensor
    datagram, and verifying + judging one as the bridge does (MAC, replay window, echo), against
    packing / unpacking the same datagram without authentication. Returns microseconds per datagram
    (median of 5 rounds of ``n``) and the datagram sizes in bytes.

    Parameters
    ----------
    n : int, optional
        Datagrams per round.
    channels : int, optional
        ADC channels per sensor datagram.

    Returns
    -------
    dict
        Times [us per datagram] and sizes [bytes].
    """
    from statistics import median

    from . import protocol as proto

    a = Authenticator(os.urandom(32))
    counts = tuple(range(channels))

    def rounds(fn) -> float:
        out = []
        for _ in range(5):
            t0 = time.perf_counter()
            fn()
            out.append((time.perf_counter() - t0) / n * 1e6)
        return median(out)

    seqs = range(1, n + 1)
    signed = [proto.pack_sensor(s, s, counts, auth=a, echo=1) for s in seqs]
    plain = [proto.pack_sensor(s, s, counts) for s in seqs]

    def verify_all():
        g = LinkGuard(start=0, echo_window=1 << 62)
        g.next_seq()
        for d in signed:
            x = proto.unpack_sensor(d, auth=a)
            g.accept(x.seq, x.echo)

    return {
        "sign_us": rounds(lambda: [proto.pack_sensor(s, s, counts, auth=a, echo=1) for s in seqs]),
        "pack_unauthenticated_us": rounds(lambda: [proto.pack_sensor(s, s, counts) for s in seqs]),
        "verify_and_judge_us": rounds(verify_all),
        "unpack_unauthenticated_us": rounds(lambda: [proto.unpack_sensor(d) for d in plain]),
        "mac_only_us": rounds(lambda: [a.tag(d) for d in plain]),
        "datagram_bytes_authenticated": len(signed[0]),
        "datagram_bytes_unauthenticated": len(plain[0]),
        "datagrams_per_round": n,
    }
