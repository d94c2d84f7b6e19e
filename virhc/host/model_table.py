"""``python -m virhc models``: every shipped model under every basic controller, one table.

For each model: IK (the reference map, open loop; for a force input the reference force, 0),
LQR and RHC at the model's own rate and horizon (its tuning; 10 Hz and 15 steps unless it says
otherwise) on the host firmware over the model's built-in reference, nominal generic plant;
RHC also on the emulated board for its instruction counts (``--no-board`` skips it). Prints the markdown table the
README carries, writes ``models.json`` and ``models.png`` (each model's tracking under RHC).
"""
from __future__ import annotations

import json
from pathlib import Path

from tqdm import tqdm

from virhc.models import MODELS

from .model_loop import ModelLoopSettings, model_codec
from .model_run import run_model

CONTROLLERS = ("ik", "lqr", "rhc")
DURATION_S = 12.0  # a period of crane3d's figure eight, longer than the others' periods


def _runs(models, board: bool):
    for name in models:
        for controller in CONTROLLERS:
            yield name, controller, "host"
        if board:
            yield name, "rhc", "qemu"


def measure(out: Path, models=None, board: bool = True, progress: bool = True) -> list[dict]:
    """Run the table's cases; one summary dict per run (as ``run --model`` writes)."""
    models = list(models or MODELS)
    runs = list(_runs(models, board))
    rows = []
    for name, controller, target in tqdm(runs, desc="models", disable=not progress):
        own = model_codec(MODELS[name]).classes["Configure"]()  # the model's own rate and horizon
        settings = ModelLoopSettings(controller=controller, rate_hz=own.rate_hz, horizon=own.horizon,
                                     duration_s=DURATION_S)
        res = run_model(name, target, out / f"{name}_{controller}_{target}", settings, "nominal", progress=False)
        rows.append(res["summary"])
    return rows


def markdown(rows: list[dict]) -> str:
    by = {(r["model"], r["controller"], r["target"]): r for r in rows}
    models = list(dict.fromkeys(r["model"] for r in rows))
    lines = ["| model | nq / nx / nu / ny | rate, N | RMS IK | RMS LQR | RMS RHC | RHC iterations (median / max) "
             "| RHC solve, host (median / max) | RHC board instructions (median / max) | board flash / RAM |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for name in models:
        m = MODELS[name]
        rhc = by[(name, "rhc", "host")]
        cells = [name, f"{m.nq} / {m.nx} / {m.nu} / {m.ny}", f"{rhc['rate_hz']:g} Hz, {rhc['horizon']}"]
        cells += [f"{by[(name, c, 'host')]['rms_error']:.4f}" for c in CONTROLLERS]
        cells.append(f"{rhc['iterations_median']:g} / {rhc['iterations_max']}")
        cells.append(f"{rhc['compute_us_median']:g} / {rhc['compute_us_max']} us")
        board = by.get((name, "rhc", "qemu"), {}).get("board")
        if board:
            ins, elf = board["instructions_per_step"], board["elf"] or {}
            cells.append(f"{ins['median']:,} / {ins['max']:,}")
            cells.append(f"{elf.get('flash_bytes', 0):,} / {elf.get('ram_bytes', 0):,} B")
        else:
            cells += ["-", "-"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot(out: Path, rows: list[dict]) -> Path:
    """Each model's outputs and references under RHC, from the runs' trace.csv."""
    import csv

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    models = list(dict.fromkeys(r["model"] for r in rows))
    fig, axes = plt.subplots(len(models), 1, figsize=(8, 2.4 * len(models)), squeeze=False)
    for ax, name in zip(axes[:, 0], models):
        with (out / f"{name}_rhc_host" / "trace.csv").open() as f:
            data = list(csv.DictReader(f))
        t = [float(r["t"]) for r in data]
        for y in MODELS[name].outputs:
            line, = ax.plot(t, [float(r[y]) for r in data], lw=1.4, label=y)
            ax.plot(t, [float(r[f"ref_{y}"]) for r in data], "--", lw=0.9, color=line.get_color())
        r = next(r for r in rows if r["model"] == name and r["controller"] == "rhc")
        ax.set_title(f"{name}: RHC (N = {r['horizon']}) at {r['rate_hz']:g} Hz; dashed: reference", fontsize=9)
        ax.legend(loc="upper right", fontsize=7, ncol=len(MODELS[name].outputs))
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    fig.tight_layout()
    path = out / "models.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def cmd_models(args) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = measure(out, args.models, board=not args.no_board, progress=not args.no_progress)
    (out / "models.json").write_text(json.dumps(rows, indent=2) + "\n")
    table = markdown(rows)
    (out / "models.md").write_text(table + "\n")
    print(table)
    print(f"wrote {out / 'models.json'}  {out / 'models.md'}  {plot(out, rows)}")
    return 0


def add_arguments(p) -> None:
    p.add_argument("--out", default="out/models", metavar="DIR", help="output directory (default out/models)")
    p.add_argument("--models", nargs="+", metavar="NAME", help=f"only these (default all: {', '.join(MODELS)})")
    p.add_argument("--no-board", action="store_true", help="skip the emulated board runs")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
