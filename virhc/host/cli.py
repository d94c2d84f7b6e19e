"""``python -m virhc`` (console script ``virhc``): closed-loop runs and the paper's experiments."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .arg_types import substeps as substeps_arg
from .arg_types import nonnegative_float as _nonnegative_float, positive_float as _positive_float, \
    positive_int as _positive_int, probability as _probability
from .plant import SCENARIOS as CRANE_SCENARIOS  # another model has nominal and realistic
from .board_sizing import add_sizing_arguments, apply_sizing_arguments
from .qemu import BOARDS, DEFAULT_BOARD, BoardAction
from .settings import CONTROLLERS

_BOARD_HELP = ("the emulated board of --target qemu: m7 (Cortex-M7, mps2-an500, double precision, default) or "
               "m4f (Cortex-M4F, mps2-an386, single precision on its FPU; the crane's firmware of make board-m4f, "
               "any other model's built into build-board-m4f-<name>/)")


def _param(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    try:
        return name.strip(), float(value) if sep else float("nan")
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected NAME=NUMBER, got {text!r}") from None


def _add_model_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", default="crane", metavar="NAME|FILE.py",
                   help="the system: a shipped model (crane, pendcart, crane3d, cartpole) or the path of a model "
                        "file (MODEL = MechanicalModel(...)); its firmware is built when missing (default crane)")


def _add_run_options(p: argparse.ArgumentParser) -> None:
    from virhc.codegen.discretizations import DISCRETIZATIONS

    _add_model_option(p)
    p.add_argument("--discretization", choices=DISCRETIZATIONS, default="vi",
                   help="the discrete map the controller's model steps with: vi (the midpoint VI, default), "
                        "vi-left (all forcing on the left end), euler or rk4 (explicit, on the continuous "
                        "equations; docs/discretizations.md); its firmware is generated and built "
                        "into build-<model>-<map>/ when missing")
    p.add_argument("--controller", choices=list(CONTROLLERS), default="rhc",
                   help="ik: the reference map, open loop (the crane's inverse kinematics); lqr: LQR about rest where "
                        "the reference starts; rhc: "
                        "receding horizon; full-ff / full-fb: full-horizon plan without / with feedback "
                        "(default rhc)")
    p.add_argument("--rate", type=_positive_float, metavar="HZ",
                   help="control rate (default: the model's; 10 Hz for the crane, 30 Hz for the cart-pole)")
    p.add_argument("--horizon", type=_positive_int, metavar="N",
                   help="RHC window in steps (default: the model's; 15 for the crane)")
    p.add_argument("--duration", type=_positive_float, default=10.0, metavar="S", help="run length (default 10 s)")
    p.add_argument("--scenario", choices=list(CRANE_SCENARIOS), default="nominal",
                   help="plant: nominal (ideal, exact), realistic (camera noise, 30 ms servo lag, mismatch), "
                        "limited (realistic with servos at 1.5 m/s and 4 m/s^2), or one part of realistic "
                        "(servo, sensing, mismatch); another model than the crane: nominal or realistic")
    p.add_argument("--target", default="host",
                   help="host (the firmware on a pty), inproc (the firmware's code in this process, through the "
                        "core's binding; any model), qemu (the emulated board), or a pyserial URL / device path")
    p.add_argument("--board", choices=list(BOARDS), default=DEFAULT_BOARD, action=BoardAction, help=_BOARD_HELP)
    add_sizing_arguments(p)
    p.add_argument("--seed", type=int, default=0, help="plant noise seed (default 0)")
    p.add_argument("--realtime", action="store_true",
                   help="pace ticks by the wall clock; late commands are deadline misses (default: lockstep)")
    p.add_argument("--reference", metavar="FILE.csv|mouse",
                   help="stream timestamped points of the tracked output (t, then the model's outputs: for the "
                        "crane t, xm, ym) from a CSV file, or drag them with the mouse (a window: needs a display; implies "
                        "--realtime)")
    p.add_argument("--cold-start", action="store_true", help="RHC: roll out the reference inputs each tick (the paper)")
    p.add_argument("--max-iterations", type=int, default=0, help="RHC iteration cap per tick (0 = none)")
    p.add_argument("--budget-us", type=int, default=0, help="optimizer budget per tick (0 = 80%% of the period)")
    p.add_argument("--tolerance", type=_positive_float, default=1e-6, help="RHC |dcost| tolerance (default 1e-6)")
    p.add_argument("--param", type=_param, action="append", default=[], metavar="NAME=VALUE",
                   help="a model parameter of the controller (CONFIGURE params: calibration without a rebuild; "
                        "the simulated plant keeps its own), e.g. --param m=0.13; repeatable")
    p.add_argument("--plant-param", type=_param, action="append", default=[], metavar="NAME=VALUE",
                   help="another model than the crane: a parameter of the simulated plant (the true system; "
                        "the controller keeps the model's or --param's), e.g. --plant-param m=0.15 for a "
                        "heavier payload than the controller assumes; repeatable")
    p.add_argument("--servo-tau", type=_nonnegative_float, metavar="S",
                   help="the controller's model of its actuators: each kinematic input's velocity servo lags "
                        "with this time constant (0 = ideal); default: the scenario's (30 ms on realistic, "
                        "0 on nominal)")
    p.add_argument("--latency", type=_nonnegative_float, metavar="S",
                   help="the age of each measurement on arrival, which the estimator compensates (at most one "
                        "period; 0 = none); default: the scenario's (one 30 fps frame on realistic)")
    p.add_argument("--substeps", type=substeps_arg, default=None, metavar="K|auto",
                   help="VI steps per control interval: the controller's model steps 1 / (rate * K) at a time, "
                        "so a model with a mode faster than the period runs at a low rate; auto: the smallest K "
                        "whose first window rolls out and whose one-interval prediction is within 5 mm of 16 "
                        "substeps' (docs/models.md); default 1")
    p.add_argument("--input-bounds", action=argparse.BooleanOptionalAction, default=None,
                   help="RHC plans within the speed and acceleration limits (a force input: its range) and "
                        "the model's path constraints (relaxed log barriers; docs/constraints.md) instead of "
                        "leaving them to the final clamp; default: as the scenario asks (on for limited)")
    p.add_argument("--terminal-lqr", action=argparse.BooleanOptionalAction, default=None,
                   help="RHC's terminal cost is the LQR's cost-to-go about the reference's start (the DARE of "
                        "the weights) instead of the terminal weights, so that a short horizon weighs the swing "
                        "it leaves behind; default: as the scenario asks (on for limited)")
    p.add_argument("--corrupt-prob", type=_probability, default=0.0, metavar="P",
                   help="inject: flip one bit in this share of the MEASUREMENT frames sent (the firmware drops "
                        "them: a lost tick, the plant keeps the previous command)")
    p.add_argument("--drop-prob", type=_probability, default=0.0, metavar="P",
                   help="inject: leave out this share of the MEASUREMENT frames")
    p.add_argument("--setup-corrupt-prob", type=_probability, default=0.0, metavar="P",
                   help="inject: flip one bit in this share of the other frames (HELLO, CONFIGURE, START, "
                        "REFERENCE_POINT, STOP; requests are sent again)")
    p.add_argument("--setup-drop-prob", type=_probability, default=0.0, metavar="P",
                   help="inject: leave out this share of the other frames")
    p.add_argument("--fault-seed", type=int, default=1, metavar="K", help="seed of the injected faults (default 1)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _settings(args):
    from .settings import RunSettings

    given = {k: v for k, v in (("rate_hz", args.rate), ("horizon", args.horizon)) if v is not None}
    return RunSettings(controller=args.controller, **given, duration_s=args.duration,
                       scenario=args.scenario, seed=args.seed, cold_start=args.cold_start,
                       max_iterations=args.max_iterations, budget_us=args.budget_us, tolerance=args.tolerance,
                       realtime=args.realtime or args.reference == "mouse", reference=args.reference,
                       params=dict(args.param), servo_tau=args.servo_tau, latency_s=args.latency,
                       input_bounds=args.input_bounds, terminal_lqr=args.terminal_lqr,
                       substeps=1 if args.substeps is None else args.substeps)


def cmd_run(args) -> int:
    from . import run_config

    given = run_config.explicit_flags(args)  # before anything reads args: unwraps the defaults
    _build_sized_board_firmware(args)
    if args.config is not None:  # every model, the crane too, on the generic path (virhc.host.model_run)
        return run_config.run_from_cli(args, given)
    if args.model != "crane" or args.discretization != "vi":
        return _run_generic_model(args)
    from .experiment import run_one

    settings = _settings(args)
    settings.validate()
    settings.substeps = settings.resolved_substeps()  # auto: once, before the run
    res, paths = run_one(settings, args.target, Path(args.out), progress=not args.no_progress,
                         corrupt_prob=args.corrupt_prob, drop_prob=args.drop_prob,
                         setup_corrupt_prob=args.setup_corrupt_prob, setup_drop_prob=args.setup_drop_prob,
                         seed_faults=args.fault_seed)
    from .report import format_summary

    print(format_summary(res["summary"], paths))
    return 0


def _build_sized_board_firmware(args) -> None:
    """--small / --horizon-capacity: the board's firmware of that sizing, built into its own tree."""
    sizing = apply_sizing_arguments(args)
    if not sizing.suffix():
        return
    if args.target != "qemu":
        raise ValueError("--small and --horizon-capacity size a board's firmware: use them with --target qemu")
    from virhc.models import get_model

    from .model_run import ensure_board_firmware

    try:
        model = get_model(args.model)
    except KeyError as err:
        raise ValueError(err.args[0]) from None
    # Built into the sizing's own tree, which every later board run of this process opens
    # (targets.board_build_dir and model_run.build_dir carry the sizing).
    ensure_board_firmware(model, args.model, args.discretization)


def _run_generic_model(args) -> int:
    from virhc.models import get_model

    from .model_run import check_generic_options, format_model_summary, run_model, settings_from_args

    try:
        model = get_model(args.model)
    except KeyError as err:
        raise ValueError(err.args[0]) from None
    check_generic_options(args)
    from .link import FaultInjection

    faults = FaultInjection(args.corrupt_prob, args.drop_prob, args.setup_corrupt_prob, args.setup_drop_prob,
                            args.fault_seed)
    res = run_model(args.model, args.target, Path(args.out), settings_from_args(args, model), args.scenario,
                    progress=not args.no_progress, faults=faults, mouse=args.reference == "mouse")
    print(format_model_summary(res["summary"], res["paths"]))
    return 0


def cmd_table1(args) -> int:
    from .model_experiments import model_table1

    model_table1(args.model, Path(args.out), args.target, args.scenario, rates=args.rates, seed=args.seed,
                 progress=not args.no_progress, jobs=args.jobs, scheduler=args.scheduler)
    return 0


def cmd_fig1(args) -> int:
    from .model_experiments import model_fig1

    model_fig1(args.model, Path(args.out), args.target, args.scenario, rates=args.rates, horizons=args.horizons,
               jobs=args.jobs, progress=not args.no_progress, scheduler=args.scheduler)
    return 0


def cmd_bench(args) -> int:
    from .bench import run_bench

    return run_bench(Path(args.out), quick=args.quick, board=not args.no_board, progress=not args.no_progress,
                     model=args.model, peers=args.peers)


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="python -m virhc",
        description="Drive a virhc model's firmware (host build, emulated board, or a real board) against a "
                    "simulated plant through the serial protocol, and reproduce the paper's experiments "
                    "(the planar crane's).",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n"
               "  python -m virhc run --controller rhc --rate 10 --horizon 15 --out out/rhc10\n"
               "  python -m virhc run --target qemu --rate 30 --out out/board30\n"
               "  python -m virhc run --model pendcart --controller lqr --out out/pendcart\n"
               "  python -m virhc table1 --out out/table1\n"
               "  python -m virhc fig1 --out out/fig1\n"
               "  python -m virhc soak --ticks 100000 --out out/soak\n"
               "  python -m virhc models --out out/models\n"
               "  python -m virhc ablation --out out/ablation\n"
               "  python -m virhc sweep examples/robustness.toml --out out/robustness")
    from virhc.codegen.__main__ import version_line  # one version line for both CLIs

    ap.add_argument("--version", action="version", version=version_line())
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="one closed-loop run: summary.json, trace.csv, tracking.png",
                       formatter_class=argparse.RawDescriptionHelpFormatter,
                       epilog="examples:\n"
                              "  python -m virhc run --config run.toml --out out/run      # a run file (TOML)\n"
                              "  python -m virhc run --config out/run/summary.json --seed 3   # repeat it, another seed\n"
                              "run files: every CONFIGURE field by name plus the run's own keys; see "
                              "virhc/host/run_config.py and docs/sweeps.md")
    _add_run_options(p)
    p.add_argument("--out", default="out/run", metavar="DIR", help="output directory (default out/run)")
    p.add_argument("--config", metavar="FILE.toml|summary.json",
                   help="a run file (TOML or JSON), or a summary.json whose `config` key it reads: the run it "
                        "describes, with the flags given explicitly over it; runs on the generic path (also the "
                        "crane: scenarios nominal, realistic)")
    from .run_config import track_explicit

    track_explicit(p)  # so that only flags given explicitly override a run file
    p.set_defaults(func=cmd_run)
    for name, func, help_ in (("table1", cmd_table1, "the paper's Table 1 and Fig. 2: 5 controllers x 3 rates "
                                                     "(another model: RMS tracking error)"),
                              ("fig1", cmd_fig1, "the paper's Fig. 1: cost (another model: RMS tracking error) and "
                                                 "compute time against the horizon")):
        q = sub.add_parser(name, help=help_, description=help_ + ". A sweep (docs/sweeps.md): the runs go as "
                           "dask.distributed tasks, each saved in OUT/runs/ with its folder; started again, the "
                           "saved runs are skipped.")
        _add_model_option(q)
        q.add_argument("--out", default=f"out/{name}", metavar="DIR")
        q.add_argument("--target", default="host", help="host, inproc, qemu, or a pyserial URL")
        q.add_argument("--board", choices=list(BOARDS), default=DEFAULT_BOARD, action=BoardAction, help=_BOARD_HELP)
        q.add_argument("--scenario", default="nominal", choices=["nominal", "realistic"],
                       help="the generic plant (virhc/host/model_plant.py): nominal (default) or realistic; the "
                            "crane's own scenarios (limited, servo, sensing, mismatch): `virhc run --scenario`")
        q.add_argument("--rates", type=_positive_float, nargs="+", default=[6.0, 10.0, 30.0] if name == "table1" else [10.0, 30.0])
        q.add_argument("--seed", type=int, default=0)
        q.add_argument("--no-progress", action="store_true")
        q.add_argument("--jobs", type=_positive_int, default=2, metavar="N",
                       help="LocalCluster worker processes: parallel runs (default 2)")
        q.add_argument("--scheduler", metavar="ADDRESS",
                       help="a dask scheduler (tcp://host:8786) instead of a LocalCluster")
        if name == "fig1":
            q.add_argument("--horizons", type=float, nargs="+", metavar="SECONDS",
                           default=[0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.5, 2.0, 3.0],
                           help="horizon lengths in seconds (default 0.1 .. 3.0)")
        q.set_defaults(func=func)
    from .soak import add_arguments as add_soak_arguments, cmd_soak

    k = sub.add_parser("soak", help="long RHC run with a streamed reference: firmware and host memory over time",
                       description="Run RHC for --ticks ticks in lockstep with one streamed reference point per "
                                   "tick, sampling the RSS of crane_fw and of the host; writes soak.json and "
                                   "soak.png (RSS against tick).")
    add_soak_arguments(k)
    k.set_defaults(func=cmd_soak)
    from .model_table import add_arguments as add_models_arguments, cmd_models

    m = sub.add_parser("models", help="every shipped model under IK, LQR and RHC (host and board): one table",
                       description="Run every shipped model's built-in reference under IK, LQR and RHC at "
                                   "10 Hz on its host firmware (RHC also on the emulated board), building "
                                   "firmware as needed; prints the README's table, writes models.json, "
                                   "models.md and models.png.")
    add_models_arguments(m)
    m.set_defaults(func=cmd_models)
    from .ablation import add_arguments as add_ablation_arguments, cmd_ablation

    a = sub.add_parser("ablation", help="which properties of the VI matter: every discrete map x controller x rate x "
                                        "scenario against the same plant",
                       description="Run every discrete map (vi, vi-left, euler, rk4) behind the same firmware for "
                                   "every controller, rate and plant scenario against the same continuous plant; "
                                   "writes ablation.json, ablation.md, ablation.png and ablation_drift.png "
                                   "(tracking, normed cost, the map's predicted constraint drift and error, its "
                                   "undamped energy, the estimator's error, solver figures, failures as rows).")
    add_ablation_arguments(a)
    a.set_defaults(func=cmd_ablation)
    from .sweep import add_arguments as add_sweep_arguments, cmd_sweep

    w = sub.add_parser("sweep", help="many runs of one run file on Dask: a grid and/or Monte Carlo draws, resumable",
                       formatter_class=argparse.RawDescriptionHelpFormatter,
                       description="Expand a sweep file ([base] run settings, [grid] lists, [monte_carlo] draws) "
                                   "into runs, run each as a dask.distributed task (a LocalCluster of one "
                                   "worker process per core, or --scheduler), and write DIR/sweep.parquet, "
                                   "sweep.csv, sweep.md and sweep.png. Each finished run is saved in DIR/runs/; "
                                   "started again, the sweep skips them.",
                       epilog="examples:\n"
                              "  python -m virhc sweep examples/robustness.toml --out out/robustness\n"
                              "  python -m virhc sweep examples/robustness.toml --out out/robustness "
                              "--scheduler tcp://host:8786")
    add_sweep_arguments(w)
    w.set_defaults(func=cmd_sweep)
    sub.add_parser("codegen", add_help=False,
                   help="generate the models' C and the protocol files (`virhc codegen --help`)")
    from .build_command import add_arguments as add_build_arguments, cmd_build

    c = sub.add_parser("build", help="generate and build a model's firmware (host and/or board), print its path",
                       description="Generate a model's C (a model file's) and build its firmware, as a run does "
                                   "when it is missing; prints the path of each binary.",
                       epilog="example: virhc build --model my_model.py --target host --target qemu")
    add_build_arguments(c)
    c.set_defaults(func=cmd_build)
    b = sub.add_parser("bench", help="benchmark: C++ solver, board, Python reference, CasADi/IPOPT")
    _add_model_option(b)
    b.add_argument("--out", default="out/bench", metavar="DIR")
    b.add_argument("--quick", action="store_true", help="a smoke run: small N, few steps")
    b.add_argument("--no-board", action="store_true", help="skip the emulated board")
    b.add_argument("--peers", action="store_true",
                   help="also run peer NMPC controllers closed loop on the same plant (acados SQP-RTI and SQP in "
                        ".venv-acados, made by tools/setup-acados-venv.sh; CasADi + IPOPT) next to the firmware's "
                        "RHC: tracking, limit violations, time per step (docs/peers.md)")
    b.add_argument("--no-progress", action="store_true")
    b.set_defaults(func=cmd_bench)
    return ap


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["codegen"]:  # the generator keeps its own parser (also `python -m virhc.codegen`)
        from virhc.codegen.__main__ import main as codegen_main

        return codegen_main(argv[1:])
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except (RuntimeError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
