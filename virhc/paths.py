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
