"""``python -m virhc models``: every shipped model under every basic controller, one table.

For each model: IK (the reference map, open loop; for a force input the reference force, 0),
LQR and RHC at the model's own rate and horizon (its tuning; 10 Hz and 15 steps unless it says
otherwise) on the host firmware over the model's built-in reference, nominal generic plant;
RHC also on each emulated board (``--boards``: the Cortex-M7 in double, the Cortex-M4F in float)
for its instruction counts and footprint, in the default build (sized to the board's RAM) and in
the small RHC-only build (``--small``; ``--no-small`` skips it, ``--no-board`` every board run). Prints the markdown table
the README carries, writes ``models.json`` and ``models.png`` (each model's tracking under RHC).
"""
from __future__ import annotations

import json
from pathlib import Path

from tqdm import tqdm

from virhc.models import MODELS

from .model_loop import ModelLoopSettings, model_codec
from .model_run import run_model
from .board_sizing import select_sizing
from .qemu import BOARDS, select_board

CONTROLLERS = ("ik", "lqr", "rhc")
DURATION_S = 12.0  # a period of crane3d's figure eight, longer than the others' periods


def _runs(models, boards, small: bool):
    for name in models:
        for controller in CONTROLLERS:
            yield name, controller, "host", None, False
        for board in boards:
            yield name, "rhc", "qemu", board, False
            if small:
                yield name, "rhc", "qemu", board, True


def _key(summary: dict) -> tuple:
    board = summary.get("board", {}).get("name") if summary["target"] == "qemu" else None
    return summary["model"], summary["controller"], summary["target"], board, summary.get("small_build", False)


def measure(out: Path, models=None, boards=tuple(BOARDS), progress: bool = True, small: bool = True) -> list[dict]:
    """Run the table's cases; one summary dict per run (as ``run --model`` writes; a small build's
    has ``small_build`` true)."""
    models = list(models or MODELS)
    runs = list(_runs(models, boards, small))
    rows = []
    try:
        for name, controller, target, board, small_build in tqdm(runs, desc="models", disable=not progress):
            own = model_codec(MODELS[name]).classes["Configure"]()  # the model's own rate and horizon
            settings = ModelLoopSettings(controller=controller, rate_hz=own.rate_hz, horizon=own.horizon,
                                         duration_s=DURATION_S)
            if board is not None:
                select_board(board)
            select_sizing(small=small_build)
            where = f"{target}-{board}{'-small' if small_build else ''}" if board else target
            res = run_model(name, target, out / f"{name}_{controller}_{where}", settings, "nominal", progress=False)
            rows.append(dict(res["summary"], small_build=small_build))
    finally:
        select_sizing()
    return rows


def markdown(rows: list[dict]) -> str:
    by = {_key(r): r for r in rows}
    models = list(dict.fromkeys(r["model"] for r in rows))
    boards = list(dict.fromkeys(k[3] for k in by if k[3] is not None))
    builds = [False] + ([True] if any(k[4] for k in by) else [])
    precision = {k[3]: r["board"]["precision"] for k, r in by.items() if k[3] is not None}
    head = ["model", "nq / nx / nu / ny", "rate, N", "RMS IK", "RMS LQR", "RMS RHC", "RHC iterations (median / max)",
            "RHC solve, host (median / max)"]
    for b in boards:
        for small in builds:
            build = " small" if small else ""
            head += [f"RHC {b.upper()}{build} ({precision[b]}) instructions (median / max)",
                     f"{b.upper()}{build} flash / RAM"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name in models:
        m = MODELS[name]
        rhc = by[(name, "rhc", "host", None, False)]
        cells = [name, f"{m.nq} / {m.nx} / {m.nu} / {m.ny}", f"{rhc['rate_hz']:g} Hz, {rhc['horizon']}"]
        cells += [f"{by[(name, c, 'host', None, False)]['rms_error']:.4f}" for c in CONTROLLERS]
        cells.append(f"{rhc['iterations_median']:g} / {rhc['iterations_max']}")
        cells.append(f"{rhc['compute_us_median']:g} / {rhc['compute_us_max']} us")
        for b in boards:
            for small in builds:
                board = by.get((name, "rhc", "qemu", b, small), {}).get("board")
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
        r = next(r for r in rows if r["model"] == name and r["controller"] == "rhc" and r["target"] == "host")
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
    rows = measure(out, args.models, boards=() if args.no_board else args.boards, progress=not args.no_progress,
                   small=not args.no_small)
    (out / "models.json").write_text(json.dumps(rows, indent=2) + "\n")
    table = markdown(rows)
    (out / "models.md").write_text(table + "\n")
    print(table)
    print(f"wrote {out / 'models.json'}  {out / 'models.md'}  {plot(out, rows)}")
    return 0


def add_arguments(p) -> None:
    p.add_argument("--out", default="out/models", metavar="DIR", help="output directory (default out/models)")
    p.add_argument("--models", nargs="+", metavar="NAME", help=f"only these (default all: {', '.join(MODELS)})")
    p.add_argument("--boards", nargs="+", choices=list(BOARDS), default=list(BOARDS), metavar="BOARD",
                   help=f"the emulated boards RHC runs on (default all: {', '.join(BOARDS)}; the M4F in float)")
    p.add_argument("--no-board", action="store_true", help="skip the emulated board runs")
    p.add_argument("--no-small", action="store_true", help="skip the small builds' board runs")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
