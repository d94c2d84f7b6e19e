"""Figures people look at: tracking of one run, Fig. 2 (payload x of all runs), Fig. 1."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from codegen.models import CRANE


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def tracking_plot(res: dict, path: Path, title: str) -> None:
    plt = _plt()
    s = res["summary"]
    t, q, qr, err = res["t"], res["q_true"], res["q_ref"], res["error"]
    tr = res["trace"]
    fig, axes = plt.subplots(2, 2, figsize=(12, 7))
    ax = axes[0, 0]
    ax.plot(qr[:, 0], qr[:, 1], "k--", lw=1, label="reference")
    ax.plot(q[:, 0], q[:, 1], lw=1.5, label="payload (true)")
    ax.plot(q[:, 2], np.full_like(q[:, 2], CRANE.params["h0"]), lw=3, alpha=0.4, label="robot on its rail")
    ax.set_xlabel("x [m]"); ax.set_ylabel("y [m]"); ax.set_title("payload path"); ax.legend(loc="lower right")
    ax.set_aspect("equal", adjustable="datalim")
    ax = axes[0, 1]
    ax.plot(t, err * 100)
    ax.set_xlabel("t [s]"); ax.set_ylabel("|payload - reference| [cm]")
    ax.set_title(f"tracking error: RMS {s['rms_error_m'] * 100:.2f} cm, max {s['max_error_m'] * 100:.1f} cm")
    ax = axes[1, 0]
    ax.plot(t, qr[:, 0], "k--", lw=1, label="x ref")
    ax.plot(t, q[:, 0], label="x payload")
    ax.plot(t, qr[:, 1], "k:", lw=1, label="y ref")
    ax.plot(t, q[:, 1], label="y payload")
    ax.set_xlabel("t [s]"); ax.set_ylabel("[m]"); ax.legend(ncol=2, fontsize=8)
    ax = axes[1, 1]
    ok = tr.tel_ok[: tr.n]
    tt = t[: tr.n][ok]
    ax.plot(tt, tr.tick_us[: tr.n][ok] / 1e3, ".", ms=3, label="tick (handling)")
    ax.plot(tt, tr.compute_us[: tr.n][ok] / 1e3, ".", ms=3, label="optimizer")
    ax.axhline(1e3 / s["rate_hz"], color="gray", ls="--", lw=1, label="period dt")
    ax.set_yscale("log"); ax.set_xlabel("t [s]"); ax.set_ylabel("firmware time per tick [ms]")
    ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig2_plot(runs: dict, path: Path, rates) -> None:
    """Payload x over time of every (controller, rate) run, one panel per rate."""
    plt = _plt()
    fig, axes = plt.subplots(len(rates), 1, figsize=(10, 3 * len(rates)), sharex=True, squeeze=False)
    for ax, rate in zip(axes[:, 0], rates):
        ref_drawn = False
        for (controller, r), res in runs.items():
            if r != rate:
                continue
            if not ref_drawn:
                ax.plot(res["t"], res["q_ref"][:, 0], "k--", lw=1, label="reference")
                ref_drawn = True
            ax.plot(res["t"], res["q_true"][:, 0], lw=1.2, label=res["label"])
        ax.set_ylabel("payload x [m]"); ax.set_title(f"{rate:g} Hz"); ax.legend(fontsize=7, ncol=3)
    axes[-1, 0].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig1_plot(rows: list[dict], path: Path) -> None:
    """Normed cost and compute time per step against horizon length, per rate."""
    plt = _plt()
    rates = sorted({r["rate_hz"] for r in rows})
    fig, axes = plt.subplots(1, len(rates), figsize=(6 * len(rates), 4.2), squeeze=False)
    for ax, rate in zip(axes[0], rates):
        rr = sorted((r for r in rows if r["rate_hz"] == rate), key=lambda r: r["horizon"])
        h = np.array([r["horizon"] / rate for r in rr])
        ax.plot(h, [r["normed_cost"] for r in rr], "o-", color="tab:blue", label="normed cost")
        ax.set_xlabel("horizon length [s]"); ax.set_ylabel("normed cost", color="tab:blue"); ax.set_yscale("log")
        ax2 = ax.twinx()
        mean = np.array([r["solve_us_mean"] for r in rr]) / 1e3
        std = np.array([r["solve_us_std"] for r in rr]) / 1e3
        ax2.plot(h, mean, "s-", color="tab:red", label="compute time per step")
        low = np.maximum(mean - std, np.array([r["solve_us_min"] for r in rr]) / 1e3)  # skewed: keep it visible
        ax2.fill_between(h, low, mean + std, color="tab:red", alpha=0.2, label="+- one std")
        ax2.axhline(1e3 / rate, color="gray", ls="--", lw=1, label="dt")
        ax2.set_ylabel("compute time per step [ms]", color="tab:red"); ax2.set_yscale("log")
        ax.set_title(f"{rate:g} Hz")
        lines = ax.get_lines()[:1] + ax2.get_lines()
        ax.legend(lines, [l.get_label() for l in lines], fontsize=8, loc="upper center")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
