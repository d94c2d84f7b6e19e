"""The bench <-> peer-process protocol: one JSON object per line, on the peer's stdin/stdout.

Why a process at all: acados brings its own CasADi, which must not be loaded next to the
project's pinned one, so it runs in .venv-acados and only numbers cross. Standard library
only: both venvs import this file (acados_peer.py by path).

Exchange (the bench speaks first; every request gets exactly one reply):

    -> {"op": "configure", ...settings}         <- {"ok": true, "build_s": s, ...}
    -> {"op": "step", "x": [...], "yref": [[...]...], "yref_e": [...]}
                                                 <- {"ok": true, "u": [v_xr, v_r], "solve_us": ..,
                                                     "step_us": .., "iterations": n, "status": s}
    -> {"op": "stop"}                            <- {"ok": true}, and the process exits
    any failure                                  <- {"ok": false, "error": "..."}

stdout carries nothing else: a peer sends its libraries' chatter to stderr (serve() does).
"""
from __future__ import annotations

import json
import os
import select
import subprocess
import sys
import tempfile


def encode(msg: dict) -> str:
    """One line of JSON (floats as repr: a double survives the round trip exactly)."""
    return json.dumps(msg, separators=(",", ":"), allow_nan=False) + "\n"


def decode(line: str) -> dict:
    msg = json.loads(line)
    if not isinstance(msg, dict):
        raise ValueError(f"peer protocol: expected a JSON object, got {line[:80]!r}")
    return msg


class PeerError(RuntimeError):
    """The peer process failed or answered with an error."""


class PeerProcess:
    """The bench's end: start ``argv`` with ``env``, send requests, read replies."""

    def __init__(self, argv: list[str], env: dict | None = None, cwd: str | None = None, timeout_s: float = 600.0):
        self.argv = argv
        # stderr to a file, not a pipe: a chatty build could fill a pipe nobody reads and stall the peer.
        self.log = tempfile.TemporaryFile(mode="w+")
        self.proc = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self.log,
                                     text=True, bufsize=1, env=env, cwd=cwd)
        self.timeout_s = timeout_s

    def request(self, msg: dict) -> dict:
        try:
            self.proc.stdin.write(encode(msg))
            self.proc.stdin.flush()
            # One reply per request, so nothing is buffered ahead: waiting on the fd is exact.
            ready, _, _ = select.select([self.proc.stdout], [], [], self.timeout_s)
            if not ready:
                self.proc.kill()
                raise PeerError(f"peer process {self.argv[-1]}: no reply to {msg.get('op')!r} in {self.timeout_s:g} s")
            line = self.proc.stdout.readline()
        except (BrokenPipeError, OSError):
            line = ""
        if not line:
            raise PeerError(f"peer process {self.argv[-1]} ended: {self._stderr_tail()}")
        reply = decode(line)
        if not reply.get("ok", False):
            raise PeerError(f"peer process {self.argv[-1]}: {reply.get('error', reply)}")
        return reply

    def _stderr_tail(self) -> str:
        try:
            self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            return "no reply (still running)"
        self.log.seek(0)
        return self.log.read()[-3000:] or f"exit code {self.proc.returncode}"

    def close(self) -> None:
        if self.proc.poll() is None:
            try:
                self.request({"op": "stop"})
            except PeerError:
                pass
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        for f in (self.proc.stdin, self.proc.stdout, self.log):
            f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def serve(make_controller, stdin=None, stdout=None) -> int:
    """The peer's end: answer requests until "stop" or end of input.

    ``make_controller(config)`` -> an object with ``info`` (dict) and ``step(msg) -> dict``.
    The real stdout is kept for the protocol and fd 1 is pointed at stderr, so whatever a
    library prints (acados's build, C printf) cannot corrupt the stream.
    """
    if stdout is None:
        out = os.fdopen(os.dup(1), "w", buffering=1)
        os.dup2(2, 1)
        sys.stdout = sys.stderr
    else:
        out = stdout
    inp = stdin or sys.stdin
    controller = None
    for line in inp:
        if not line.strip():
            continue
        try:
            msg = decode(line)
            op = msg.get("op")
            if op == "configure":
                controller = make_controller(msg)
                reply = {"ok": True, **controller.info}
            elif op == "step":
                if controller is None:
                    raise ValueError("step before configure")
                reply = {"ok": True, **controller.step(msg)}
            elif op == "stop":
                out.write(encode({"ok": True}))
                out.flush()
                return 0
            else:
                raise ValueError(f"unknown op {op!r}")
        except Exception as err:  # noqa: BLE001 - every failure goes back to the bench as a reply
            reply = {"ok": False, "error": f"{type(err).__name__}: {err}"}
        out.write(encode(reply))
        out.flush()
    return 0


class _Echo:
    """A stand-in controller for the protocol's tests: u = -(x[0], x[1]), no solver."""

    def __init__(self, config):
        self.info = {"build_s": 0.0, "echo": config}

    def step(self, msg):
        x = msg["x"]
        return {"u": [-x[0], -x[1]], "solve_us": 0.0, "step_us": 0.0, "iterations": 0, "status": 0,
                "n_yref": len(msg.get("yref", []))}


if __name__ == "__main__":
    # `python peer_protocol.py --echo`: the protocol without any solver (tests/test_peers.py).
    if sys.argv[1:] != ["--echo"]:
        print("usage: python virhc/host/peers/peer_protocol.py --echo   (a stand-in peer for tests)", file=sys.stderr)
        sys.exit(2)
    sys.exit(serve(_Echo))
