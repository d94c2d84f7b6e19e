"""Helpers for tests that talk to the real firmware binary over the real link."""
from __future__ import annotations

import os
from pathlib import Path


from virhc.host import protocol as proto
from virhc.host.settings import RunSettings
from virhc.host.targets import start_host_firmware


def host_target(built: Path, faults=None):
    os.environ["VIRHC_FIRMWARE"] = str(built / "bin" / "crane_fw")
    return start_host_firmware(faults)


def configure_message(**overrides) -> proto.Configure:
    msg = RunSettings().configure_message()
    for k, v in overrides.items():
        setattr(msg, k, v)
    return msg
