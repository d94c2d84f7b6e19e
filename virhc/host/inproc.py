"""The firmware in this process: the core module's firmware (virhc/host/core_binding.py) behind a
pyserial-like port, so that virhc.host.link.Link and everything above it run unchanged.

There is one firmware per core module, hence per process and model: starting a second
in-process target resets the first (``firmware_init`` is a power-up). The firmware runs only
when the port is used: a write hands the bytes to it and runs one poll (so a MEASUREMENT is
answered before write returns, in lockstep); a read polls it until bytes come or the timeout
passes, the firmware's own watchdog seeing real time meanwhile.
"""
from __future__ import annotations

import time

from . import protocol as proto
from .core_binding import load
from .link import FaultInjection, Link
from .targets import Target, _hello

# How long one poll of an idle firmware may wait for input while a read waits: short, so a
# read's timeout is honoured to about this, long enough not to spin.
POLL_WAIT_US = 1000


class InProcessPort:
    """What Link uses of a pyserial port (write, flush, read, in_waiting, timeout,
    reset_input_buffer, close, name), on the in-process firmware of ``core``."""

    def __init__(self, core, timeout: float | None = 0.05, target: proto.Target = proto.Target.HOST):
        self._core = core
        self.timeout = timeout
        self.name = self.port = f"inproc:{core.model}"
        self._rx = bytearray()
        self.is_open = True
        core.firmware_init(int(target))

    def _check_open(self) -> None:
        if not self.is_open:
            raise OSError("in-process port is closed")

    def _poll(self, data: bytes = b"", wait_us: int = 0) -> None:
        self._rx += self._core.firmware_exchange(bytes(data), wait_us)

    def write(self, data) -> int:
        self._check_open()
        self._poll(bytes(data))
        return len(data)

    def flush(self) -> None:
        self._check_open()

    @property
    def in_waiting(self) -> int:
        self._check_open()
        self._poll()
        return len(self._rx)

    def read(self, size: int = 1) -> bytes:
        """Up to ``size`` bytes: returns once there are ``size``, or when ``timeout`` has passed
        (None: wait for all of them), as pyserial's read does."""
        self._check_open()
        deadline = None if self.timeout is None else time.monotonic() + self.timeout
        self._poll()
        while len(self._rx) < size:
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                break
            wait = POLL_WAIT_US if left is None else max(0, min(POLL_WAIT_US, int(left * 1e6)))
            self._poll(wait_us=wait)
        out = bytes(self._rx[:size])
        del self._rx[:size]
        return out

    def reset_input_buffer(self) -> None:
        self._check_open()
        self._poll()
        self._rx.clear()

    def close(self) -> None:
        self.is_open = False


def start_in_process(model: str = "crane", faults: FaultInjection | None = None, timeout: float = 10.0,
                     build_dir=None, description=None, discretization: str = "vi") -> Target:
    """The firmware of ``model`` in this process (target name ``inproc``), from its core module
    (virhc/host/core_binding.py: build/ for the crane, build-<model>/ otherwise), its INFO checked as
    start_host_firmware (crane) or start_model_firmware (any other model) checks the pty firmware's.
    ``description``: the model's MechanicalModel (a model file's; default: the shipped model of
    that name), checked against INFO with the map ``discretization``."""
    core = load(model, build_dir)
    if model == "crane" and description is None:
        link = Link(InProcessPort(core), faults)
        hello = _hello
    else:
        from virhc.models import get_model

        from .model_loop import hello as model_hello, model_codec

        description = description if description is not None else get_model(model)
        link = Link(InProcessPort(core), faults, codec=model_codec(description))
        hello = lambda lk, t: model_hello(lk, description, t, discretization)  # noqa: E731
    try:
        return Target("inproc", link, hello(link, timeout))
    except BaseException:
        link.close()
        raise
