"""Log-log Allan deviation figure (needs the ``plot`` extra: matplotlib)."""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

__all__ = ["PlotError", "plot_adev"]


class PlotError(RuntimeError):
    """matplotlib is missing or the figure cannot be written."""


def plot_adev(out: str | os.PathLike,
              panels: Sequence[tuple[str, str, Sequence[tuple[str, Sequence[float],
                                                              Sequence[float]]]]],
              title: str) -> None:
    """Write a log-log ADEV figure: one panel per sensor (unit), one line per axis.

    Parameters
    ----------
    out : str or os.PathLike
        Output image path (format from the suffix, e.g. ``.png``).
    panels : sequence of (panel_title, unit, lines)
        ``lines`` is a sequence of (axis name, τ values in s, ADEV in ``unit``).
    title : str
        Figure title.

    Raises
    ------
    PlotError
        matplotlib is not installed, or the file cannot be written.
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise PlotError("--plot needs matplotlib: pip install 'imulog[plot]'") from None
    fig, axs = plt.subplots(1, len(panels), figsize=(6.5 * len(panels), 5), dpi=100,
                            squeeze=False)
    try:
        for ax, (ptitle, unit, lines) in zip(axs[0], panels, strict=True):
            for name, t, a in lines:
                ax.loglog(np.asarray(t), np.asarray(a), marker=".", label=name)
            ax.set_xlabel("averaging time τ [s]")
            ax.set_ylabel(f"Allan deviation σ(τ) [{unit}]")
            ax.set_title(ptitle)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend()
        fig.suptitle(title)
        fig.tight_layout()
        try:
            fig.savefig(out)
        except (OSError, ValueError) as e:
            raise PlotError(f"cannot write plot {os.fspath(out)}: {e}") from None
    finally:
        plt.close(fig)
