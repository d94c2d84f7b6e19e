"""The libFuzzer harnesses of tests/fuzz, briefly, so that their verdict counts in pytest.

* the checked-in corpus (tests/fuzz/corpus/<harness>/seeds and regressions/) replays
  clean: every input that once crashed a harness is a regression test;
* each harness fuzzes for VIRHC_FUZZ_SECONDS (default 30) without a crash or a failed
  invariant (the persistent corpus in build-fuzz/corpus/ grows from run to run);
* the seeds are what tests/fuzz/make_seeds.py writes, and their frames carry this
  protocol's version (virhc.host.protocol.VERSION; the harnesses use proto::kVersion).

Needs clang++ with libFuzzer (Debian: clang, libclang-rt-14-dev; tools/ensure-fuzz-deps.sh
installs them as root), else skipped. Long campaigns: FUZZ_SECONDS=600 tools/fuzz.sh.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
FUZZ_SH = ROOT / "tools" / "fuzz.sh"
HARNESSES = ("fuzz_decoders", "fuzz_firmware")
SECONDS = int(os.environ.get("VIRHC_FUZZ_SECONDS", "30"))


def _libfuzzer_missing() -> str | None:
    """Why the harnesses cannot be built here, or None."""
    clang = shutil.which("clang++")
    if clang is None:
        return "clang++ not found (Debian: clang libclang-rt-14-dev; tools/ensure-fuzz-deps.sh as root)"
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "probe.cpp"
        src.write_text('#include <cstddef>\n#include <cstdint>\n'
                       'extern "C" int LLVMFuzzerTestOneInput(const uint8_t*, size_t) { return 0; }\n')
        proc = subprocess.run([clang, "-fsanitize=fuzzer,address,undefined", str(src), "-o", str(Path(tmp) / "probe")],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            return f"clang++ cannot link -fsanitize=fuzzer (libclang-rt-14-dev missing?): {proc.stderr.strip()[:300]}"
    return None


@pytest.fixture(scope="module")
def fuzz_env() -> dict[str, str]:
    why = _libfuzzer_missing()
    if why:
        pytest.skip(f"FUZZ SKIPPED: {why}")
    env = dict(os.environ)
    env.setdefault("PYTHON", sys.executable)
    return env


def _run(env: dict[str, str], seconds: int, *harnesses: str, timeout: float, replay: bool = True
         ) -> subprocess.CompletedProcess:
    env = dict(env, FUZZ_SECONDS=str(seconds), FUZZ_REPLAY="1" if replay else "0")
    return subprocess.run([str(FUZZ_SH), *harnesses], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=timeout)


def _report(proc: subprocess.CompletedProcess) -> str:
    return f"tools/fuzz.sh exit {proc.returncode}\n{proc.stdout[-6000:]}\n{proc.stderr[-3000:]}"


def test_corpus_replays_clean(fuzz_env):
    """Build, then every seed and regression input once: no crash, no failed invariant."""
    proc = _run(fuzz_env, 0, timeout=900)
    assert proc.returncode == 0, _report(proc)
    for h in HARNESSES:
        assert f"{h}: replayed" in proc.stdout, _report(proc)


@pytest.mark.parametrize("harness", HARNESSES)
def test_fuzz_briefly(fuzz_env, harness):
    """A short campaign per harness (VIRHC_FUZZ_SECONDS): no crash; prints execs/s and coverage."""
    if SECONDS <= 0:
        pytest.skip("VIRHC_FUZZ_SECONDS=0")
    proc = _run(fuzz_env, SECONDS, harness, timeout=SECONDS + 600, replay=False)  # replay: the test above
    print(proc.stdout)
    assert proc.returncode == 0, _report(proc)
    assert f"{harness}: " in proc.stdout and "execs/s" in proc.stdout, _report(proc)


def test_seeds_are_current():
    """tests/fuzz/corpus/*/seeds are exactly what tests/fuzz/make_seeds.py writes."""
    proc = subprocess.run([sys.executable, str(ROOT / "tests" / "fuzz" / "make_seeds.py"), "--check"], cwd=ROOT,
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_seed_frames_carry_the_protocol_version():
    """Every good frame of the decoder seeds is of virhc.host.protocol.VERSION (regenerate after a bump)."""
    from virhc.host import protocol as p

    seeds = ROOT / "tests" / "fuzz" / "corpus" / "fuzz_decoders" / "seeds"
    checked = 0
    for path in sorted(seeds.glob("vector_*")):
        if path.name.startswith(("vector_bad_", "vector_reject_")):
            continue
        packet = p.cobs_decode(path.read_bytes()[:-1])
        assert packet[0] == p.VERSION, path.name
        checked += 1
    assert checked >= len(p.MESSAGE_CLASSES)
