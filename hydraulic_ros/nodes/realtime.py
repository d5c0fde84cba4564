"""Real-time settings of a node process: SCHED_FIFO, the PM QoS CPU wake-up latency, GC freezing.

The first two are opt-in through environment variables that every node's
``main()`` reads before ``rclpy.init`` (:func:`apply_realtime_from_env`), so
the DDS and executor threads created later inherit them:

* ``HYDRAULIC_ROS_RT_PRIORITY=50``: SCHED_FIFO at that priority (needs root or
  CAP_SYS_NICE; ignored otherwise).
* ``HYDRAULIC_ROS_CPU_LATENCY_US=0``: hold a PM QoS CPU wake-up latency request
  (the kernel's ``/dev/cpu_dma_latency``, what cyclictest holds while it
  measures) for the process's life: idle CPUs stay in states that wake within
  that many microseconds (0: polling idle; costs power).

Why (measured, see the loop benchmark in docs/developer/benchmarks.md): on this KVM guest
(cpuidle-haltpoll, guest halt polling off) waking a halted vCPU is the largest
single cost of a DDS hop: loop benchmark p50 0.53 -> 0.28 periods, p99 0.95 ->
0.41-0.49 with the request held.

:func:`freeze_gc` is not opt-in: every node calls it once it is built.
"""
from __future__ import annotations

import gc
import os
import struct

CPU_LATENCY_ENV = "HYDRAULIC_ROS_CPU_LATENCY_US"
RT_PRIORITY_ENV = "HYDRAULIC_ROS_RT_PRIORITY"


def freeze_gc() -> None:
    """Move everything allocated so far (rclpy, numba, numpy: some 10^5 objects) out of the cyclic
    garbage collector's reach. Call once the node is built: full collections then scan only what the
    loop allocates, instead of pausing the process for tens of ms every few seconds."""
    gc.collect()
    gc.freeze()


def _open_cpu_latency_request(us: int) -> int | None:
    try:
        fd = os.open("/dev/cpu_dma_latency", os.O_WRONLY)
    except OSError:
        return None
    try:
        os.write(fd, struct.pack("<i", max(0, int(us))))
    except OSError:
        os.close(fd)
        return None
    return fd


class CpuWakeupLatency:
    """PM QoS CPU wake-up latency request for the duration of a ``with`` block (module docstring).
    ``with CpuWakeupLatency(0) as held:`` -- ``held`` is False where not permitted (needs root or the
    device's group); nothing else changes then."""

    def __init__(self, us: int = 0):
        self.us = int(us)
        self.fd = None

    def __enter__(self) -> bool:
        if self.fd is None:
            self.fd = _open_cpu_latency_request(self.us)
        return self.fd is not None

    def __exit__(self, *exc) -> None:
        self.release()

    def release(self) -> None:
        """Withdraw the wake-up latency request [us] (close the device file); no-op when none is held."""
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None


_PROCESS_LATENCY_REQUEST: CpuWakeupLatency | None = None


def hold_cpu_wakeup_latency(us: int = 0) -> bool:
    """:class:`CpuWakeupLatency` for the rest of this process's life (a node's ``main()``); False
    where not permitted. The kernel drops the request when the process exits.

    Parameters
    ----------
    us : int, optional
        Wake-up latency requested [us].

    Returns
    -------
    bool
        Whether the request is held.
    """
    global _PROCESS_LATENCY_REQUEST
    if _PROCESS_LATENCY_REQUEST is None or _PROCESS_LATENCY_REQUEST.fd is None:
        _PROCESS_LATENCY_REQUEST = CpuWakeupLatency(us)
    return _PROCESS_LATENCY_REQUEST.__enter__()


def apply_cpu_latency_from_env(var: str = CPU_LATENCY_ENV) -> bool:
    """Opt-in :func:`hold_cpu_wakeup_latency` from ``$HYDRAULIC_ROS_CPU_LATENCY_US`` (an integer >= 0;
    unset or empty: no request).

    Parameters
    ----------
    var : str, optional
        Environment variable.

    Returns
    -------
    bool
        Whether a request is held.
    """
    val = os.environ.get(var, "").strip()
    if not val:
        return False
    try:
        us = int(val)
    except ValueError:
        return False
    return us >= 0 and hold_cpu_wakeup_latency(us)


def apply_rt_priority_from_env(var: str = RT_PRIORITY_ENV) -> int:
    """Opt-in SCHED_FIFO: if ``$HYDRAULIC_ROS_RT_PRIORITY`` is 1..99, switch this thread to it *before*
    rclpy.init. Returns the priority applied (0: none; failures, e.g. no CAP_SYS_NICE, are ignored).

    Parameters
    ----------
    var : str, optional
        Environment variable.

    Returns
    -------
    int
        The priority applied, 0: none.
    """
    try:
        prio = int(os.environ.get(var, "0") or 0)
    except ValueError:
        return 0
    if not 1 <= prio <= 99:
        return 0
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
    except (AttributeError, OSError):
        return 0
    return prio


def apply_realtime_from_env() -> None:
    """Both opt-in settings, for a node's ``main()`` before rclpy.init."""
    apply_rt_priority_from_env()
    apply_cpu_latency_from_env()
