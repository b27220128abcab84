"""Closed-loop plots for people: output, input, sliding variable, adaptive gain (PNG).

Axes carry units (the model's time unit and variables), the title names the
thesis figure, and compared controllers share the axes.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

__all__ = ["plot_scenario"]


def plot_scenario(path: Path, runs: dict, *, title: str, time_unit: str, output: str,
                  input_name: str, input_op: float) -> Path:
    """One PNG with four panels; ``runs`` maps a label to a SimResult."""
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    for label, res in runs.items():
        axes[0].plot(res.t, res.y, label=f"y, {label}" if res.extra else label)
        for name, values in res.extra.items():
            axes[0].plot(res.t, values, linestyle="--", label=f"{name}, {label}")
        axes[1].step(res.t, res.u + input_op, where="post", label=label)
        axes[2].plot(res.t, res.delta, label=label)
        axes[3].plot(res.t, res.k_hat, label=label)
    first = next(iter(runs.values()))
    axes[0].plot(first.t, first.r, "k--", linewidth=0.8, label="setpoint")
    axes[0].set_ylabel(f"{output} − {output}_op")
    axes[1].set_ylabel(f"{input_name}")
    lo, hi = first.u_limits
    for lim in (lo, hi):
        axes[1].axhline(lim + input_op, color="grey", linewidth=0.6, linestyle=":")
    axes[2].set_ylabel("sliding variable δ̂")
    axes[3].set_ylabel("adaptive gain k̂")
    axes[3].set_xlabel(f"time [{time_unit}]")
    for ax in axes:
        ax.grid(True, linewidth=0.3)
    axes[0].legend(loc="best", fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
