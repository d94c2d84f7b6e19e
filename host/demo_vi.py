"""Interim demo: the compiled generated VI driven open loop along the reference.

Feeds the superellipse's inverse-kinematics inputs to the crane, stepping the
compiled C (the code the firmware runs) through its test driver, and plots
where the payload goes against where it should go.
"""
from __future__ import annotations

import argparse
import subprocess
from pathlib import Path

import numpy as np

import codegen
from host.reference import Superellipse


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--build", type=Path, default=Path("build"), help="CMake build directory")
    ap.add_argument("--out", type=Path, default=Path("out/demo"), help="output directory")
    ap.add_argument("--rate", type=float, default=10.0, help="step rate [Hz]")
    args = ap.parse_args(argv)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    mdl = codegen.load_model("crane", dt=1.0 / args.rate)
    ref = Superellipse()
    steps = int(round(ref.tper * args.rate))
    t = np.arange(steps + 1) * mdl.dt
    q_ref = ref.configs(t)
    x0 = np.r_[q_ref[0], 0.0, -mdl.dt * mdl.params["m"] * mdl.params["g"] / 2, 0.0, 0.0]
    request = " ".join(["rollout", str(steps)] + [repr(float(v)) for v in np.r_[x0, mdl.prm, q_ref[1:, 2:].ravel()]])
    exe = args.build / "bin" / "vi_driver_crane"
    out = subprocess.run([str(exe)], input=request + "\n", capture_output=True, text=True, check=True).stdout
    xs = np.vstack([x0, np.array(out.split(), dtype=float).reshape(steps, mdl.nx)])
    err = np.linalg.norm(xs[:, :2] - q_ref[:, :2], axis=1)
    args.out.mkdir(parents=True, exist_ok=True)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    ax1.plot(q_ref[:, 0], q_ref[:, 1], "k--", label="reference")
    ax1.plot(xs[:, 0], xs[:, 1], label="payload (open-loop IK inputs)")
    ax1.set_xlabel("x [m]"); ax1.set_ylabel("y [m]"); ax1.axis("equal"); ax1.legend()
    ax2.plot(t, err * 100); ax2.set_xlabel("t [s]"); ax2.set_ylabel("payload error [cm]")
    fig.suptitle(f"crane VI (compiled generated C), {args.rate:g} Hz, open loop")
    fig.tight_layout()
    fig.savefig(args.out / "vi_open_loop.png", dpi=120)
    print(f"open-loop IK through the compiled VI at {args.rate:g} Hz: {steps} steps, "
          f"RMS payload error {np.sqrt(np.mean(err**2)) * 100:.1f} cm, max {err.max() * 100:.1f} cm")
    print(f"plot: {args.out / 'vi_open_loop.png'}")
    print("(the firmware closed loop replaces this demo when the runtime lands)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
