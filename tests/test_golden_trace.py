"""Golden-trace regression: seeded lockstep runs whose COMMAND / TELEMETRY sequence is
recorded once (tests/golden/*.json) and compared on every test run, so that any change of
behaviour is seen, not only a change of the summary figures.

Runs (nominal scenario, lockstep, seed 0, the release firmware build/bin/crane_fw):
RHC N = 15 at 10 Hz for 5 s, and LQR at 10 Hz for 5 s. Per tick: COMMAND tick, mode,
flags, velocity, target; TELEMETRY iterations, solver status, measurement status, cost;
and the STARTED reply. Commands must agree within 1e-9 (absolute), costs within 1e-9
relative, integers exactly.

Re-record (after an intended change of behaviour; rebuild build/ first):

    cmake --build build -j1 && .venv/bin/python tests/test_golden_trace.py --record
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
for p in (str(ROOT), str(HERE)):
    if p not in sys.path:
        sys.path.insert(0, p)

GOLDEN = HERE / "golden"
RERECORD = "cmake --build build -j1 && .venv/bin/python tests/test_golden_trace.py --record"
CMD_ABS_TOL = 1e-9
COST_REL_TOL = 1e-9
CASES = {
    "rhc_n15_10hz_5s": dict(controller="rhc", rate_hz=10.0, horizon=15, duration_s=5.0),
    "lqr_10hz_5s": dict(controller="lqr", rate_hz=10.0, horizon=15, duration_s=5.0),
}


def run_case(name: str, firmware: Path) -> dict:
    """Run one case on ``firmware`` and return its trace as plain JSON-able data."""
    from virhc.host.runner import run_closed_loop
    from virhc.host.settings import RunSettings
    from virhc.host.targets import start_host_firmware

    settings = RunSettings(scenario="nominal", seed=0, **CASES[name])
    old = os.environ.get("VIRHC_FIRMWARE")
    os.environ["VIRHC_FIRMWARE"] = str(firmware)
    try:
        target = start_host_firmware()
        try:
            res = run_closed_loop(settings, target, progress=False)
        finally:
            target.close()
    finally:
        if old is None:
            os.environ.pop("VIRHC_FIRMWARE", None)
        else:
            os.environ["VIRHC_FIRMWARE"] = old
    trace = res["trace"]
    ticks = []
    for cmd, tel in zip(trace.commands, trace.telemetry):
        row = {"tick": None, "mode": None, "flags": None, "velocity": None, "target": None,
               "iterations": None, "solver_status": None, "measurement_status": None, "cost": None}
        if cmd is not None:
            row.update(tick=cmd.tick, mode=cmd.mode, flags=cmd.flags, velocity=list(cmd.velocity),
                       target=list(cmd.target))
        if tel is not None:
            row.update(iterations=tel.iterations, solver_status=tel.solver_status,
                       measurement_status=tel.measurement_status, cost=tel.cost)
        ticks.append(row)
    s = res["summary"]
    return {"case": name, "settings": CASES[name], "scenario": "nominal", "seed": 0, "mode": "lockstep",
            "firmware": s["firmware"], "start": {k: s["start"][k] for k in ("status", "iterations", "cost")},
            "rms_error_m": s["rms_error_m"], "ticks": ticks, "rerecord": RERECORD}


def _close(a: float, b: float, abs_tol: float = 0.0, rel_tol: float = 0.0) -> bool:
    if a is None or b is None:
        return a is b
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= max(abs_tol, rel_tol * max(abs(a), abs(b)))


def differences(golden: dict, now: dict, limit: int = 10) -> list[str]:
    """What differs, tick by tick (at most ``limit`` lines)."""
    out = []
    if golden["firmware"]["model_hash"] != now["firmware"]["model_hash"]:
        out.append(f"model hash {now['firmware']['model_hash']} != golden {golden['firmware']['model_hash']}")
    gs, ns = golden["start"], now["start"]
    if gs["status"] != ns["status"] or gs["iterations"] != ns["iterations"] or \
            not _close(gs["cost"], ns["cost"], rel_tol=COST_REL_TOL):
        out.append(f"STARTED {ns} != golden {gs}")
    if len(golden["ticks"]) != len(now["ticks"]):
        out.append(f"{len(now['ticks'])} ticks != golden {len(golden['ticks'])}")
    for k, (g, n) in enumerate(zip(golden["ticks"], now["ticks"])):
        for key in ("tick", "mode", "flags", "iterations", "solver_status", "measurement_status"):
            if g[key] != n[key]:
                out.append(f"tick {k}: {key} {n[key]} != golden {g[key]}")
        for key in ("velocity", "target"):
            if (g[key] is None) != (n[key] is None) or (g[key] is not None and not all(
                    _close(a, b, abs_tol=CMD_ABS_TOL) for a, b in zip(g[key], n[key]))):
                out.append(f"tick {k}: {key} {n[key]} != golden {g[key]} (tolerance {CMD_ABS_TOL:g})")
        if not _close(g["cost"], n["cost"], rel_tol=COST_REL_TOL):
            out.append(f"tick {k}: cost {n['cost']!r} != golden {g['cost']!r}")
        if len(out) >= limit:
            break
    return out[:limit]


def record(firmware: Path) -> None:
    GOLDEN.mkdir(exist_ok=True)
    for name in CASES:
        data = run_case(name, firmware)
        path = GOLDEN / f"{name}.json"
        path.write_text(json.dumps(data, indent=1) + "\n")
        print(f"wrote {path.relative_to(ROOT)}: {len(data['ticks'])} ticks, rms {data['rms_error_m']:.5f} m")


# --- pytest ------------------------------------------------------------------------------
try:
    import pytest
except ImportError:  # the recorder does not need pytest
    pytest = None

if pytest is not None:
    @pytest.mark.parametrize("name", list(CASES))
    def test_golden_trace(built, name):
        path = GOLDEN / f"{name}.json"
        assert path.is_file(), f"{path} is missing: record it with `{RERECORD}`"
        golden = json.loads(path.read_text())
        now = run_case(name, built / "bin" / "crane_fw")
        diff = differences(golden, now)
        assert not diff, ("the COMMAND / TELEMETRY sequence changed:\n  " + "\n  ".join(diff) +
                          f"\nIf the change is intended, re-record with `{RERECORD}`.")
        assert all(row["tick"] is not None for row in now["ticks"])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="record or check the golden traces (tests/golden/)")
    ap.add_argument("--record", action="store_true", help="run the cases and (re)write tests/golden/*.json")
    ap.add_argument("--firmware", type=Path, default=None, help="crane_fw to use (default: build/bin/crane_fw)")
    args = ap.parse_args(argv)
    from virhc.host.targets import firmware_path

    firmware = args.firmware or firmware_path()
    if args.record:
        record(firmware)
        return 0
    bad = 0
    for name in CASES:
        golden = json.loads((GOLDEN / f"{name}.json").read_text())
        diff = differences(golden, run_case(name, firmware))
        print(f"{name}: {'OK' if not diff else 'CHANGED'}")
        for line in diff:
            print("  " + line)
        bad += bool(diff)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
