"""Thesis-style figures (7.5-7.12) of closed-loop runs."""
from __future__ import annotations

import os


def _figure_for(run, title: str, path: str) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = run.t
    fig, ax = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
    ax[0].plot(t, run["x_ref"] * 1e3, "k--", lw=1, label="setpoint")
    ax[0].plot(t, run["x_p_true"] * 1e3, lw=1.2, label="piston position")
    ax[0].set_ylabel("position [mm]")
    ax[0].legend(loc="best")
    ax[0].set_title(title)
    ax[1].plot(t, run["u"], lw=1, label="u (sent)")
    ax[1].plot(t, run["u_linear"], lw=0.8, alpha=0.8, label="linear part")
    ax[1].plot(t, run["u_robust"], lw=0.8, alpha=0.8, label="robust part")
    ax[1].set_ylim(-11, 11)
    ax[1].set_ylabel("control [V]")
    ax[1].legend(loc="best", fontsize=8)
    ax[2].plot(t, run["s"], lw=0.8)
    ax[2].set_ylabel("sliding variable s [m/s^2]")
    ax[3].plot(t, run["x_v_true"], lw=0.8)
    ax[3].set_ylabel("spool x_v [V]")
    ax[3].set_xlabel("time [s]")
    for a in ax:
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def draw_demo_plots(runs: dict, out_dir: str) -> list[str]:
    """Thesis-style figures of the demo runs.

    Parameters
    ----------
    runs : dict
        Name -> :class:`~hydraulic_ros.sim.closed_loop.SimResult` (``step``, ``sine``, ``thesis_step``, ...).
    out_dir : str
        Directory of the PNG files.

    Returns
    -------
    list of str
        Paths of the figures written (position [mm], command [V], ... over time [s]).
    """
    files = []
    titles = {
        "step": "20 mm step, SMC boundary layer (eta 1e4, eps 1.0, 1 kHz) - cf. thesis fig. 7.5-7.8",
        "sine": "20 mm, 0.5 rad/s, pi/4 sine (eta 5e4, eps 5.0, 1 kHz) - cf. thesis fig. 7.9-7.12",
        "thesis_step": "20 mm step with the thesis' eta 1e4, eps 0.1 at 1 kHz (chatters)",
    }
    for key, run in runs.items():
        files.append(_figure_for(run, titles.get(key, key), os.path.join(out_dir, f"{key}.png")))
    return files
