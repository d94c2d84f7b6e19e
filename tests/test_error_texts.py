"""Every fixed ERROR text the firmware can send fits ERROR `message` whole (protocol.md
section 8): a text cut at the field's length would end mid-word.

The generated validators' texts are checked by the generator (emit_cpp refuses a longer
one); this scans the hand-written firmware and core for the texts they pass to an ERROR.
"""
from __future__ import annotations

import re

from virhc.codegen.protocol import SCHEMA
from virhc.paths import SOURCE_ROOT

MAX = int(SCHEMA.message("ERROR").field("message").count)
SOURCES = sorted([*(SOURCE_ROOT / "runtime" / "core").glob("*.[ch]pp"), SOURCE_ROOT / "runtime" / "firmware" / "firmware.cpp"])
# Lines where a text becomes an ERROR message: refuse(...), refuse_mode(...), send_error(...),
# a report's or an error's `message =`, a Refusal, and the functions that return a reason.
CARRIERS = re.compile(r"refuse\(|refuse_mode\(|send_error\(|refuse_value\(|message = |Refusal|return \"|\? \"|: \"")
LITERAL = re.compile(r'"((?:[^"\\]|\\.)*)"')


def error_texts() -> list[tuple[str, str]]:
    out = []
    for path in SOURCES:
        for line in path.read_text().splitlines():
            code = line.split("//")[0]
            if code.lstrip().startswith(("#", "static_assert")) or not CARRIERS.search(code):
                continue
            out += [(f"{path.name}: {t}", t) for t in LITERAL.findall(code)]
    return out


def test_the_scan_finds_the_firmware_texts():
    texts = {t for _, t in error_texts()}
    # A few the firmware is known to send: the scan is not vacuous.
    assert {"horizon over capacity", "START before CONFIGURE", "time: not later than the last point",
            "reference start not within limits"} <= texts
    assert len(texts) >= 25


def test_every_fixed_error_text_fits_the_message_field():
    long = [f"{where} ({len(t)} characters)" for where, t in error_texts() if len(t) > MAX]
    assert long == [], f"ERROR message holds {MAX} characters: " + "; ".join(long)
