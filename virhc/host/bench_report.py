"""bench.md and the benchmark plots."""
from __future__ import annotations

from pathlib import Path

import numpy as np

SOLVERS = ["host-firmware", "host", "board", "board-m4f", "python", "ipopt"]
LABELS = {"host-firmware": "C++ in the host firmware (its own clock)", "host": "C++ solver alone (in process)",
          "board": "emulated Cortex-M7 (board time)", "board-m4f": "emulated Cortex-M4F (board time)",
          "python": "Python reference (paper style)", "ipopt": "CasADi + IPOPT (multiple shooting)"}


def _us(v):
    return "-" if v is None else (f"{v / 1e3:.2f} ms" if v >= 1e3 else f"{v:.0f} us")


def write_report(report: dict, out: Path) -> None:
    rows = report["rows"]
    m = report["machine"]
    lines = [f"Benchmark of {report.get('model', 'crane')} on {m['cpu']} ({m['cores']} cores), {m['system']}; "
             f"tolerance |dcost| < "
             f"{report['tolerance']:g}; every figure from this one run.", "",
             "| rate | N | solver | median | p99 | max | iterations (median / max) | instructions (median / max) | "
             "mean cost | time / C++ |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: (r["rate_hz"], r["horizon"], SOLVERS.index(r["solver"]))):
        ins = "-" if r["instructions_median"] is None else f"{r['instructions_median'] / 1e6:.2f} M / {r['instructions_max'] / 1e6:.2f} M"
        it = "-" if r["iterations_median"] is None else f"{r['iterations_median']:g} / {r['iterations_max']}"
        cost = "-" if r["cost"] is None else f"{r['cost']:.6f}"
        ratio = "-" if r["ratio_to_host"] is None else f"{r['ratio_to_host']:.1f}x"
        lines.append(f"| {r['rate_hz']:g} Hz | {r['horizon']} | {r['solver']} | {_us(r['solve_us_median'])} | "
                     f"{_us(r['solve_us_p99'])} | {_us(r['solve_us_max'])} | {it} | {ins} | {cost} | {ratio} |")
    lines += ["", "Solvers: " + "; ".join(f"`{k}` = {v}" for k, v in LABELS.items()) + "."]
    boards = {r["board"]: r for r in rows if r.get("board")}
    if boards:
        lines += ["", "| board | precision | RAM (data + bss + stack) | text |", "|---|---|---|---|"]
        lines += [f"| {name} | {r['precision']} | {r['ram_bytes']:,} B | {r['text_bytes']:,} B |"
                  for name, r in boards.items()]
    if report.get("peers"):
        from .peers.bench_peers import report_lines

        lines += report_lines(report["peers"])
    (out / "bench.md").write_text("\n".join(lines) + "\n")
    _plots(rows, out)


def _plots(rows, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rates = sorted({r["rate_hz"] for r in rows})
    fig, axes = plt.subplots(1, len(rates), figsize=(6.5 * len(rates), 4.5), squeeze=False)
    for ax, rate in zip(axes[0], rates):
        for solver in SOLVERS:
            rr = sorted((r for r in rows if r["rate_hz"] == rate and r["solver"] == solver), key=lambda r: r["horizon"])
            if not rr:
                continue
            n = [r["horizon"] for r in rr]
            ax.plot(n, [r["solve_us_median"] / 1e3 for r in rr], "o-", label=LABELS[solver])
        ax.axhline(1e3 / rate, color="gray", ls="--", lw=1, label="period dt")
        ax.set_yscale("log"); ax.set_xlabel("horizon N [steps]"); ax.set_ylabel("median time per converged step [ms]")
        ax.set_title(f"{rate:g} Hz"); ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "bench_time.png", dpi=110)
    plt.close(fig)

    # Scaling: work per optimizer iteration against N, timed on the host (noisy) and
    # counted on the board (deterministic).
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for ax, solver, key, unit, label in ((axes[0], "host", "solve_us_median", 1.0, "C++ time per iteration [us]"),
                                         (axes[1], "board", "instructions_median", 1e6,
                                          "board instructions per iteration [millions]")):
        for rate in rates:
            rr = sorted((r for r in rows if r["rate_hz"] == rate and r["solver"] == solver and r[key]),
                        key=lambda r: r["horizon"])
            if len(rr) < 2:
                continue
            n = np.array([r["horizon"] for r in rr], float)
            per_iter = np.array([r[key] / max(r["iterations_median"], 1) for r in rr]) / unit
            fit = np.polyfit(n, per_iter, 1)
            ax.plot(n, per_iter, "o", label=f"{rate:g} Hz")
            ax.plot(n, np.polyval(fit, n), "-", lw=1, label=f"{rate:g} Hz fit: {fit[0]:.3g} per step + {fit[1]:.3g}")
        ax.set_xlabel("horizon N [steps]"); ax.set_ylabel(label); ax.legend(fontsize=8)
    axes[0].set_title("C++ solver alone on the host (median of the windows)")
    axes[1].set_title("emulated Cortex-M7 (instruction counts, exact)")
    fig.tight_layout()
    fig.savefig(out / "bench_scaling.png", dpi=110)
    plt.close(fig)
