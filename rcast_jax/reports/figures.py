"""Figures, one function per figure; every figure carries the result's provenance in its metadata."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def _plt():
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise RuntimeError("plots need matplotlib: pip install 'rcast-jax[plot]'") from exc
    return plt


def save(fig, path: str | Path, meta: dict | None = None) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    md = {"Software": "rcast-jax"}
    if meta:
        md["Description"] = json.dumps(meta)[:60000]
    fig.savefig(path, dpi=130, bbox_inches="tight", metadata=md)
    _plt().close(fig)
    return path


def step_descent(z, mu_qs, mu_dyn, step_height: float, title: str, path, meta=None, z_fine=None, mu_fine=None):
    """Paper Fig. 5 style: mu needed for static equilibrium against rear-wheel height z."""
    plt = _plt()
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(6.4, 5.6), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    if z_fine is not None:
        ax.plot(z_fine, mu_fine, "-", color="k", lw=1.5, label="quasi-static rocker-bogie analysis")
    else:
        ax.plot(z, mu_qs, "-", color="k", lw=1.5, label="quasi-static rocker-bogie analysis")
    ax.plot(z, mu_dyn, "o", mfc="none", color="tab:red", label="dynamic MJX simulation (PID on mu)")
    ax.set_ylabel("friction coefficient mu [-]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    ax2.plot(z, np.asarray(mu_dyn) - np.asarray(mu_qs), "o-", color="tab:red", ms=3)
    ax2.axhline(0.0, color="k", lw=0.8)
    for lim in (-0.01, 0.01):
        ax2.axhline(lim, color="0.5", ls="--", lw=0.8)
    ax2.set_ylabel("dynamic - q.s.")
    ax2.set_xlabel("rear wheel height above the lower level z [m]")
    ax2.set_xlim(step_height, 0.0)
    ax2.grid(alpha=0.3)
    return save(fig, path, meta)


QUANTITIES = (("drawbar_pull_N", "drawbar pull [N]"), ("torque_Nm", "torque [N m]"), ("sinkage_m", "sinkage [mm]"))


def single_wheel(summaries: dict, path, title: str = "", meta=None, curves: dict | None = None):
    """Drawbar pull, torque and sinkage against slip: per series the trial means with 95 % confidence
    intervals (``summaries``: label -> WheelDataset.summary() dict), optional model ``curves``
    (label -> dict slip/quantity arrays) as lines."""
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.9))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (label, sm) in enumerate(summaries.items()):
        c = colors[i % len(colors)]
        order = np.argsort(sm["slip"])
        for ax, (q, ylabel) in zip(axes, QUANTITIES):
            scale = 1e3 if q == "sinkage_m" else 1.0
            y = np.asarray(sm[f"{q}_mean"])[order] * scale
            if np.all(np.isnan(y)):
                continue
            ci = np.nan_to_num(np.asarray(sm[f"{q}_ci95"])[order] * scale)
            ax.errorbar(np.asarray(sm["slip"])[order], y, yerr=ci, fmt="o", ms=4, capsize=3, color=c,
                        label=label if curves is None else f"{label} (data)")
            ax.set_ylabel(ylabel)
    for i, (label, cv) in enumerate((curves or {}).items()):
        c = colors[i % len(colors)]
        for ax, (q, _) in zip(axes, QUANTITIES):
            if q in cv:
                scale = 1e3 if q == "sinkage_m" else 1.0
                ax.plot(cv["slip"], np.asarray(cv[q]) * scale, "-", color=c, label=f"{label} (model)")
    for ax in axes:
        ax.set_xlabel("slip s [-]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return save(fig, path, meta)
