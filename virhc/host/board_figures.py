"""Figures of the emulated board: instructions per step and the firmware's footprint."""
from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

from .qemu import ICOUNT_SHIFT, instructions_from_us, instructions_per_second


def elf_sizes(elf: Path) -> dict | None:
    """Sections of the ELF (arm-none-eabi-size): flash = code + initialized data, RAM = data + bss."""
    if shutil.which("arm-none-eabi-size") is None or not Path(elf).is_file():
        return None
    sysv = subprocess.run(["arm-none-eabi-size", "-A", "-d", str(elf)], check=True, capture_output=True,
                          text=True).stdout
    sec = {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\.\S+)\s+(\d+)\s+\d+", sysv, re.M)}
    berkeley = subprocess.run(["arm-none-eabi-size", str(elf)], check=True, capture_output=True,
                              text=True).stdout.splitlines()[1].split()
    text, data, bss = (int(v) for v in berkeley[:3])
    return {"text": text, "data": data, "bss": bss, "stack": sec.get(".stack", 0),
            "flash_bytes": text + data, "ram_bytes": data + bss - sec.get(".psram_bss", 0)}


def board_summary(tels, faults, elf: Path) -> dict:
    """What summary.json reports for a run on the emulated board."""
    steps = sorted(instructions_from_us(t.compute_us) for t in tels if t.iterations > 0)
    median = steps[len(steps) // 2] if steps else None
    return {
        "icount_shift": ICOUNT_SHIFT,
        "instructions_per_second": instructions_per_second(),
        "instructions_per_step": {"median": median, "max": steps[-1] if steps else None,
                                  "resolution": instructions_from_us(1)},
        "stack_high_water_bytes": faults.stack_high_water_bytes,
        "stack_size_bytes": faults.stack_size_bytes,
        "elf": elf_sizes(elf),
    }
