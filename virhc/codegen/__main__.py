"""``python -m virhc codegen``: regenerate or check ``generated_c/``; ``bench`` times the C."""
from __future__ import annotations

import argparse
import difflib
import sys
from pathlib import Path

from ..paths import SOURCE_ROOT
from .discretizations import DISCRETIZATIONS

DEFAULT_OUT = SOURCE_ROOT / "generated_c"


def version_line() -> str:
    """``virhc <version> (protocol v<N>, generator <G>)``: the package's version, the wire
    protocol's (virhc.host.protocol.VERSION is this schema's) and the emitted C interface's."""
    from .. import package_version
    from .protocol import SCHEMA
    from .version import GENERATOR_VERSION

    return f"virhc {package_version()} (protocol v{SCHEMA.version}, generator {GENERATOR_VERSION})"


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="python -m virhc codegen",
        description=(
            "Build every shipped model's midpoint variational integrator and its exact first "
            "and second derivatives in CasADi, and write them as malloc-free C99 into "
            "generated_c/; and write everything the protocol schema (virhc/codegen/protocol/catalog.py) "
            "generates: the firmware's C++ codec (runtime/protocol/generated/), the shared test "
            "vectors and protocol.md's tables. Output is byte-identical on every run (CasADi is pinned)."),
        epilog=(
            "examples:\n"
            "  python -m virhc codegen            regenerate generated_c/\n"
            "  python -m virhc codegen --check    exit 1 and name stale files if generated_c/ is out of date\n"
            "  python -m virhc codegen --discretization rk4 --model crane --out build-crane-rk4/generated_c\n"
            "                               RK4 behind the VI's names, for an ablation (never into generated_c/)\n"
            "  python -m virhc codegen bench      microseconds per call of the compiled C functions"),
        formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--version", action="version", version=version_line())
    ap.add_argument("command", nargs="?", choices=["generate", "bench"], default="generate",
                    help="generate (default) or bench")
    ap.add_argument("--check", action="store_true",
                    help="write nothing; exit 1 listing files that differ from what would be written")
    ap.add_argument("--diff", action="store_true", help="with --check, also print a unified diff")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT,
                    help=f"output directory of the VI (default {DEFAULT_OUT}); with another one the protocol "
                         "files (written at their places in the tree) are left alone")
    ap.add_argument("--model", action="append", metavar="NAME|FILE.py",
                    help="only this model (repeatable): a shipped model's name or the path of a model "
                         "file defining MODEL = MechanicalModel(...); default: all shipped models")
    ap.add_argument("--discretization", choices=DISCRETIZATIONS, default="vi",
                    help="the discrete map to emit behind the VI's names (virhc/codegen/discretizations.py; "
                         "default vi); any other needs an --out other than generated_c/")
    ap.add_argument("--calls", type=int, default=20000, help="bench: calls per function (default 20000)")
    return ap


def _stale(out: Path, files: dict[str, str], full_set: bool) -> list[str]:
    stale = [n for n, text in files.items()
             if not (out / n).is_file() or (out / n).read_text() != text]
    if full_set and out.is_dir():
        # Anything else with a generated name is left over from a removed model.
        stale += sorted(p.name for p in out.iterdir()
                        if p.suffix in (".c", ".h") and p.name not in files)
    return stale


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.discretization != "vi" and args.command == "bench":
        # bench runs the build tree's drivers, compiled from generated_c/: the VI.
        print("error: bench times the VI of the build tree only", file=sys.stderr)
        return 2
    if args.discretization != "vi" and args.out.resolve() == DEFAULT_OUT.resolve():
        # generated_c/ is the VI the shipped firmware runs: an ablation's map goes elsewhere.
        print(f"error: --discretization {args.discretization} needs --out DIR other than {DEFAULT_OUT}",
              file=sys.stderr)
        return 2
    from .emit import emit_all
    from ..models import MODELS, get_model

    from .model_checks import check_model

    try:
        models = [get_model(n) for n in args.model] if args.model else list(MODELS.values())
        # What only the model's numbers show, before anything is generated from it.
        for model in models:
            for warning in check_model(model):
                print(f"warning: {warning}", file=sys.stderr)
    except KeyError as err:
        print(f"error: {err.args[0]}", file=sys.stderr)
        return 2
    except ValueError as err:  # a model description that cannot work, named by its checks
        print(f"error: {err}", file=sys.stderr)
        return 2
    if args.command == "bench":
        from .bench import run_bench
        return run_bench(models, args.calls, args.model)

    files = emit_all(models, args.discretization)
    out: Path = args.out
    from .protocol.generate import ROOT, protocol_files
    # The protocol files have fixed places in the tree; a different --out is for the VI only.
    proto_files = protocol_files() if out.resolve() == DEFAULT_OUT.resolve() else {}
    if args.check:
        stale = _stale(out, files, full_set=not args.model)
        stale_proto = [p for p, text in proto_files.items() if not p.is_file() or p.read_text() != text]
        if not stale and not stale_proto:
            print(f"generated code in {out} is up to date ({len(files)} files); "
                  f"protocol files up to date ({len(proto_files)})")
            return 0
        print("stale generated code: run `python -m virhc codegen` to regenerate", file=sys.stderr)
        for name in stale:
            print(f"  {out / name}", file=sys.stderr)
            if args.diff and name in files:
                old = (out / name).read_text().splitlines(True) if (out / name).is_file() else []
                sys.stderr.writelines(difflib.unified_diff(old, files[name].splitlines(True),
                                                           f"{out / name}", "(generator)"))
        for path in stale_proto:
            print(f"  {path.relative_to(ROOT)}", file=sys.stderr)
            if args.diff:
                old = path.read_text().splitlines(True) if path.is_file() else []
                sys.stderr.writelines(difflib.unified_diff(old, proto_files[path].splitlines(True),
                                                           str(path), "(generator)"))
        return 1
    out.mkdir(parents=True, exist_ok=True)
    changed = 0
    for name, text in files.items():
        path = out / name
        if not path.is_file() or path.read_text() != text:
            path.write_text(text)
            changed += 1
    print(f"wrote {len(files)} files to {out} ({changed} changed)")
    changed = 0
    for path, text in proto_files.items():
        if not path.is_file() or path.read_text() != text:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
            changed += 1
    if proto_files:
        print(f"wrote {len(proto_files)} protocol files ({changed} changed)")
    return 0

if __name__ == "__main__":
    sys.exit(main())
