"""Build hygiene: the CLIs' --version, the CMake presets against the Makefile's build
directories, a configure that finds Eigen by itself, and the installed CMake package used by a
project outside the tree (tests/cmake_consumer/)."""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig
from importlib import metadata
from pathlib import Path

import pytest

from virhc import codegen
import virhc.codegen.__main__ as codegen_main
from virhc.host.protocol import VERSION as PROTOCOL_VERSION

ROOT = Path(__file__).resolve().parent.parent
CMAKE = shutil.which("cmake")
needs_cmake = pytest.mark.skipif(CMAKE is None, reason="cmake not installed: the CMake package is not tested")


def _pyproject_version() -> str:
    return re.search(r'^version\s*=\s*"([^"]+)"', (ROOT / "pyproject.toml").read_text(), re.M).group(1)


def _expected_version() -> str:
    try:
        return metadata.version("virhc")
    except metadata.PackageNotFoundError:
        return _pyproject_version()


# --- --version ---------------------------------------------------------------------------------
@pytest.mark.parametrize("argv", [["-m", "virhc"], ["-m", "virhc", "codegen"], ["-m", "virhc.codegen"]],
                         ids=["virhc", "virhc-codegen", "module-codegen"])
def test_version_of_the_cli_and_its_generator(argv):
    proc = subprocess.run([sys.executable, *argv, "--version"], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == (f"virhc {_expected_version()} (protocol v{PROTOCOL_VERSION}, "
                                   f"generator {codegen.GENERATOR_VERSION})")


def test_version_falls_back_to_pyproject(monkeypatch):
    """A checkout that was never pip-installed has no metadata: pyproject.toml's version."""
    def missing(name):
        raise metadata.PackageNotFoundError(name)

    monkeypatch.setattr(metadata, "version", missing)
    assert codegen_main.version_line().startswith(f"virhc {_pyproject_version()} (protocol v{PROTOCOL_VERSION}, ")


# --- presets ---------------------------------------------------------------------------------
def _makefile_variables() -> dict[str, str]:
    text = (ROOT / "Makefile").read_text()
    return dict(re.findall(r"^([A-Z_]+)\s*\?=\s*(\S+)\s*$", text, re.M))


def test_presets_match_the_makefile():
    presets = json.loads((ROOT / "CMakePresets.json").read_text())
    configure = {p["name"]: p for p in presets["configurePresets"]}
    assert {"host", "asan", "board"} <= configure.keys()
    make = _makefile_variables()
    # Each preset builds where the Makefile's target of the same build does.
    for name, variable in [("host", "BUILD"), ("asan", "ASAN_BUILD"), ("board", "BOARD_BUILD")]:
        binary_dir = configure[name]["binaryDir"]
        assert binary_dir.startswith("${sourceDir}/"), binary_dir
        assert binary_dir.removeprefix("${sourceDir}/") == make[variable], (name, variable)

    def cache(name):  # with what the preset inherits
        p = configure[name]
        inherited = cache(p["inherits"]) if "inherits" in p else {}
        return {**inherited, **p.get("cacheVariables", {})}

    assert cache("host")["CMAKE_BUILD_TYPE"] == "Release"
    assert cache("asan")["CMAKE_BUILD_TYPE"] == "RelWithDebInfo" and cache("asan")["VIRHC_SANITIZE"] == "ON"
    assert configure["board"]["toolchainFile"].endswith("cmake/arm-none-eabi.cmake")
    builds = {p["name"]: p["configurePreset"] for p in presets["buildPresets"]}
    tests = {p["name"]: p["configurePreset"] for p in presets["testPresets"]}
    assert {"host": "host", "asan": "asan", "board": "board"}.items() <= builds.items()
    assert {"host": "host", "asan": "asan"}.items() <= tests.items()


# --- configure, install, and a consumer of the package -----------------------------------------
def _env_without_prefix_path() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k != "CMAKE_PREFIX_PATH"}


def _generator() -> list[str]:
    return ["-G", "Ninja"] if shutil.which("ninja") else []


def _cmake(args: list[str], what: str, timeout: float = 300) -> subprocess.CompletedProcess:
    proc = subprocess.run([CMAKE, *args], cwd=ROOT, capture_output=True, text=True,
                          env=_env_without_prefix_path(), timeout=timeout)
    assert proc.returncode == 0, f"{what} failed:\n{proc.stdout[-3000:]}{proc.stderr[-3000:]}"
    return proc


@pytest.fixture(scope="module")
def configured(tmp_path_factory):
    """A fresh host tree, configured as `cmake -S . -B <dir>` does: no CMAKE_PREFIX_PATH at all."""
    if CMAKE is None:
        pytest.skip("cmake not installed: the CMake package is not tested")
    build = tmp_path_factory.mktemp("hygiene") / "build"
    _cmake(["-S", str(ROOT), "-B", str(build), *_generator(), "-DCMAKE_BUILD_TYPE=Release"],
           "configure without CMAKE_PREFIX_PATH")
    return build


@needs_cmake
def test_configure_finds_eigen_by_itself(configured):
    cache = (configured / "CMakeCache.txt").read_text()
    assert re.search(r"^Eigen3_DIR:PATH=.*\S", cache, re.M), "Eigen3_DIR not set"
    assert "CMAKE_PREFIX_PATH" not in re.findall(r"^(\w+):", cache, re.M)


@needs_cmake
def test_installed_package_builds_a_consumer(configured, tmp_path):
    # Only the installed libraries (not the firmware programs or tests): well under a minute.
    _cmake(["--build", str(configured), "-j", "2", "--target", "virhc_core", "virhc_firmware"],
           "building the libraries")
    prefix = tmp_path / "virhc-install"
    _cmake(["--install", str(configured), "--prefix", str(prefix)], "cmake --install")
    config = (prefix / "lib" / "cmake" / "virhc" / "virhcConfig.cmake").read_text()
    assert re.search(r"find_dependency\(Eigen3 3\.4\b", config)
    assert (prefix / "include" / "virhc" / "core" / "model.hpp").is_file()
    assert (prefix / "include" / "virhc" / "generated" / "virhc_model.h").is_file()

    eigen_prefix = sysconfig.get_paths()["purelib"] + "/cmeel.prefix"
    consumer = tmp_path / "consumer"
    _cmake(["-S", str(ROOT / "tests" / "cmake_consumer"), "-B", str(consumer), *_generator(),
            f"-DCMAKE_PREFIX_PATH={prefix};{eigen_prefix}"], "configuring tests/cmake_consumer")
    _cmake(["--build", str(consumer), "-j", "2"], "building tests/cmake_consumer")
    proc = subprocess.run([str(consumer / "virhc_consumer")], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.startswith("virhc consumer: crane ") and "step ok" in proc.stdout


def test_the_product_compiles_no_test_sources():
    """What runtime/ and cmake/ build (the firmware, the core, the Python modules a wheel ships)
    takes no file from tests/: a comment may name a test, a source or include path may not."""
    import re

    offenders = []
    for f in list((ROOT / "runtime").rglob("CMakeLists.txt")) + list((ROOT / "runtime").rglob("*.cmake")) + \
            list((ROOT / "cmake").glob("*.cmake")) + [ROOT / "CMakeLists.txt"]:
        for n, line in enumerate(f.read_text().splitlines(), 1):
            code = line.split("#", 1)[0]
            if re.search(r"tests/(cpp|fuzz)/\S+\.(c|cpp|h|hpp)\b", code):
                offenders.append(f"{f.relative_to(ROOT)}:{n}: {line.strip()}")
    assert offenders == []
    for src in list((ROOT / "runtime").rglob("*.cpp")) + list((ROOT / "runtime").rglob("*.hpp")):
        assert '#include "closed_loop.hpp"' not in src.read_text(), src
