"""Figures of the drift and target runs (the paper's Fig. 5 and Fig. 6), drawn with matplotlib's
Agg backend into PNG files (no display needed)."""

import numpy as np


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def drift_figure(rows, path, title="drift", truth=None):
    """Accumulated rotation, scale and translation against frame, as in Fig. 5.

    Parameters
    ----------
    rows : list of dict
        Per frame pair, the ``accumulated`` dict of :meth:`heliovision.sw.drift.Accumulator.to_dict`
        and ``k``.
    truth : list of dict, optional
        The same keys for the true motion, drawn dashed.
    """
    plt = _pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    series = (("rotation_deg", "accumulated rotation (deg)"), ("scale", "accumulated scale"),
              ("dx", "accumulated x translation (px)"))
    k = [r["k"] for r in rows]
    for ax, (key, label) in zip(axes, series, strict=True):
        ax.plot(k, [r["accumulated"][key] for r in rows], "-", label="estimated")
        if key == "dx":
            ax.plot(k, [r["accumulated"]["dy"] for r in rows], "-", label="estimated y")
        if truth is not None:
            ax.plot(k, [t[key] for t in truth], "k--", lw=0.8, label="true")
        bad = [r["k"] for r in rows if not r["valid"]]
        if bad:
            ax.plot(bad, [0] * len(bad), "rx", ms=4, label="invalid pair")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[-1].set_xlabel("frame")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def fig5(experiments, path):
    """The three drift experiments side by side: per experiment the accumulated quantity it tests,
    estimated and true.

    Parameters
    ----------
    experiments : dict
        Name -> ``(k, estimated, true, label)`` arrays and the y-axis label.
    """
    plt = _pyplot()
    fig, axes = plt.subplots(2, len(experiments), figsize=(5 * len(experiments), 6), sharex="col",
                             gridspec_kw={"height_ratios": [3, 1]}, squeeze=False)
    for col, (name, (k, est, true, label)) in enumerate(experiments.items()):
        top, bottom = axes[0, col], axes[1, col]
        top.plot(k, est, "b-", label="RANSAC estimate, accumulated")
        top.plot(k, true, "k--", lw=0.8, label="true")
        top.set_title(name)
        top.set_ylabel(label)
        top.grid(alpha=0.3)
        top.legend(fontsize=8)
        bottom.plot(k, np.subtract(est, true), "r-", lw=0.8)
        bottom.set_ylabel("estimate − true")
        bottom.set_xlabel("frame pair")
        bottom.grid(alpha=0.3)
    fig.suptitle("Fig. 5: similarity estimates accumulated over each sequence")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def track_figure(rows, path, dots=("red", "cyan"), truth=None, title="Fig. 6: Kalman filter estimates"):
    """Observed dot positions (triangles) and filtered estimates (crosses) in the image, as Fig. 6.

    Parameters
    ----------
    rows : list of dict
        Per frame, the ``target`` dict of :func:`heliovision.sw.processor.target_dict`.
    truth : dict, optional
        Dot name -> ``(N, 2)`` true positions, drawn as a thin line.
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 6))
    colours = {"red": "tab:red", "cyan": "tab:cyan"}
    for d in dots:
        raw = np.array([r[d]["raw"] for r in rows if r and r[d]["raw"] is not None]).reshape(-1, 2)
        est = np.array([r[d]["filtered"] for r in rows if r and r[d]["filtered"] is not None]).reshape(-1, 2)
        pred = np.array([r[d]["filtered"] for r in rows
                         if r and r[d]["filtered"] is not None and r[d]["status"] == "missing"]).reshape(-1, 2)
        if truth is not None:
            ax.plot(*np.asarray(truth[d]).T, "-", color="0.7", lw=0.8)
        ax.plot(*raw.T, "^", mfc="none", color=colours.get(d, "k"), ms=5, label=f"{d}: observed")
        ax.plot(*est.T, "+", color="k", ms=5, label=f"{d}: Kalman estimate")
        if len(pred):
            ax.plot(*pred.T, "x", color="tab:orange", ms=5, label=f"{d}: estimate while missing")
    ax.set_xlabel("x (px)")
    ax.set_ylabel("y (px)")
    ax.invert_yaxis()
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
