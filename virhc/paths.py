"""Where virhc finds its C/C++ sources and where it builds firmware.

In a checkout (the editable install of ``make setup``) both are the repository: sources at
the top, build trees ``build*/`` beside them. An installed wheel (``pip install .``) carries
the sources it needs to build any model's firmware under ``virhc/_source/`` and the crane's
host firmware under ``virhc/_bin/``; it builds under ``$VIRHC_HOME`` (default
``~/.cache/virhc``), because site-packages is no place for build trees.
"""
from __future__ import annotations

import os
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
_CHECKOUT = PACKAGE.parent


def _is_checkout() -> bool:
    return (_CHECKOUT / "CMakeLists.txt").is_file() and (_CHECKOUT / "runtime" / "core").is_dir()


IS_CHECKOUT = _is_checkout()

#: The CMake project, runtime/, cmake/, generated_c/ and tools/.
SOURCE_ROOT = _CHECKOUT if IS_CHECKOUT else PACKAGE / "_source"

#: Where build-<model>/ trees, the acados venv and generated peer code go.
WORK_ROOT = _CHECKOUT if IS_CHECKOUT else Path(os.environ.get("VIRHC_HOME", Path.home() / ".cache" / "virhc"))

#: The crane's host firmware as the wheel ships it (absent in a checkout: `make build` makes it).
BUNDLED_BIN = PACKAGE / "_bin"


def bundled(pattern: str, folder: Path, own_build: bool) -> Path | None:
    """The wheel's own copy of a built file (``pattern`` in ``folder``: BUNDLED_BIN, or the core
    modules' folder), when an installed package has nothing of the user's: never in a checkout,
    nor when VIRHC_BUILD_DIR names a build or ``own_build`` (one under WORK_ROOT exists)."""
    if IS_CHECKOUT or own_build or os.environ.get("VIRHC_BUILD_DIR"):
        return None
    found = sorted(folder.glob(pattern))
    return found[0] if found else None
