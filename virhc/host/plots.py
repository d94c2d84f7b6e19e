"""The tracking figure of one run of the crane's own loop (table1 and fig1 draw theirs in virhc.host.model_experiments)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from virhc.models import CRANE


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
