"""The diagnosis' replay of chambers behind hoses (:func:`hydraulic_ros.diagnose.balances.hydraulic_line_kernel`)
against the plant simulator, which integrates the same hoses as states of their own (11-state layout,
Rosenbrock at 0.25 ms): a different integrator, step and state layout, so an agreement is not one
code checking itself.

The thesis step in closed loop, noise-free, 3 s; the replay starts every 250-sample window from the
simulator's true chamber and port pressures and is driven by the true spool and piston position.
Measured (this commit): port-pressure error rms 4-15 Pa, largest 21-245 Pa over the four hoses below
(the sensors' noise is 2 kPa); a replay that held the ports fixed over a substep, or took the
spool's flow from the sample start, was off by 124-264 Pa rms and 0.45-4 kPa at worst. Bounds: twice
the worst measured."""
import numpy as np
import pytest

from hydraulic_ros.diagnose.balances import hydraulic_line_kernel
from hydraulic_ros.model.parameters import load_parameters
from hydraulic_ros.sim.closed_loop import simulate_closed_loop
from hydraulic_ros.sim.thesis_runs import STEP_GAINS_1KHZ, step_reference

WINDOW = 250
X_V, X_P, P1, P2, PORT1, PORT2 = 0, 2, 4, 5, 7, 8  # the simulator's 11-state layout with hoses


def _replay_error(P, y):
    """Replayed minus simulated port pressures [Pa], (windows, samples, 2)."""
    starts = np.arange(0, y.shape[0] - WINDOW, WINDOW)
    out = np.empty((len(starts), WINDOW, 2))
    sens = np.empty((len(starts), WINDOW, 2, 2))
    xv, x = np.ascontiguousarray(y[:, X_V]), np.ascontiguousarray(y[:, X_P])
    chambers = np.ascontiguousarray(y[starts][:, [P1, P2]])
    ports = np.ascontiguousarray(y[starts][:, [PORT1, PORT2]])
    hydraulic_line_kernel(P.to_array(), xv, x, 0.0, 1e-3, starts, WINDOW, chambers, ports, out, sens)
    return out - np.stack([y[s:s + WINDOW][:, [PORT1, PORT2]] for s in starts])


@pytest.mark.parametrize("resistance,volume,rms_pa,max_pa", [
    (1.5e9, 6e-6, 30.0, 500.0),   # shared recording s03's hoses (measured 15, 245)
    (3e8, 1e-6, 15.0, 300.0),     # (6, 144)
    (1e8, 1e-5, 10.0, 120.0),     # (4, 58)
    (1e7, 1e-8, 10.0, 50.0),      # the fit's lower bound, a port lag of 50 ns (4, 21)
])
def test_replay_follows_the_simulated_ports(resistance, volume, rms_pa, max_pa):
    P = load_parameters().replace(line_resistance=resistance, line_volume=volume)
    y = simulate_closed_loop(P, STEP_GAINS_1KHZ, step_reference(), 3.0).state
    assert y.shape[1] == 11
    drop = np.abs(y[:, PORT1] - y[:, P1]).max()
    err = _replay_error(P, y)
    assert np.sqrt(np.mean(err ** 2)) < rms_pa, (np.sqrt(np.mean(err ** 2)), drop)
    assert np.abs(err).max() < max_pa, (np.abs(err).max(), drop)
