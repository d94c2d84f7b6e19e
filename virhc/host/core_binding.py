"""Find and import the Python binding of the C++ core (runtime/python, nanobind).

A build writes into ``<build>/python/``:

* ``virhc_core_<model>``: the core of the build's model (``VIRHC_MODEL``): ``optimize``, ``dare``,
  ``lq``, ``barrier``, ``solve_windows``, ``firmware_init`` /
  ``firmware_exchange`` (the firmware in process, one instance per module), and ``vi``, the
  model's generated VI;
* ``virhc_vi_<model>``: the generated VI alone, for every model the build compiles.

The modules are imported by path (not from sys.path): the build tree, not an installed copy,
is what the tests and benchmarks mean to measure. An installed wheel carries the default
model's core module in ``virhc/_core/`` (cmake/python_package.cmake), used when no build of
the user's own is there.
"""
from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path
from types import ModuleType

from ..paths import PACKAGE, WORK_ROOT, bundled

DEFAULT_MODEL = "crane"
BUNDLED_MODULES = PACKAGE / "_core"


class BindingNotBuilt(FileNotFoundError):
    pass


def default_build_dir(model: str = DEFAULT_MODEL) -> Path:
    """``make build``'s tree (VIRHC_BUILD_DIR, default build/) for the default model, else the
    model's own tree ``build-<model>/`` (virhc/host/model_run.py's; VIRHC_<MODEL>_BUILD_DIR overrides)."""
    if model == DEFAULT_MODEL:
        return Path(os.environ.get("VIRHC_BUILD_DIR", WORK_ROOT / "build"))
    return Path(os.environ.get(f"VIRHC_{model.upper()}_BUILD_DIR", WORK_ROOT / f"build-{model}"))


def _module_dir(build: Path, name: str, explicit: bool) -> Path:
    """Where ``name`` is: ``<build>/python/``, or the wheel's own copy when nothing was built."""
    built = build / "python"
    if explicit or bundled(f"{name}.*", BUNDLED_MODULES, any(built.glob(f"{name}.*"))) is None:
        return built
    return BUNDLED_MODULES


def load_module(name: str, build: Path, target_hint: str, explicit: bool = True) -> ModuleType:
    """The extension module ``name`` from ``<build>/python/`` (``target_hint``: what builds it;
    ``explicit``: the caller named ``build``, so no bundled copy stands in for it)."""
    where = _module_dir(build, name, explicit)
    if name in sys.modules:  # an extension module cannot be loaded twice into one process
        module = sys.modules[name]
        if Path(module.__file__).resolve().parent != where.resolve():
            raise RuntimeError(f"{name} is already loaded from {module.__file__}; this process cannot load "
                               f"{build}'s too (one copy of an extension module per process)")
        return module
    found = sorted(where.glob(f"{name}.*.so")) + sorted(where.glob(f"{name}.so"))
    if not found:
        raise BindingNotBuilt(
            f"{name} not found in {where}: build it with `cmake --build {build} --target {name}` "
            f"({target_hint}; `make build` builds it in build/ when nanobind is installed in the venv: "
            f"pip install 'nanobind>=2.4', then reconfigure)")
    spec = importlib.util.spec_from_file_location(name, found[0])
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


def load(model: str = DEFAULT_MODEL, build_dir: Path | str | None = None) -> ModuleType:
    """The core module ``virhc_core_<model>`` of ``build_dir`` (default: :func:`default_build_dir`)."""
    build = Path(build_dir) if build_dir is not None else default_build_dir(model)
    return load_module(f"virhc_core_{model}", build, f"a tree configured with -DVIRHC_MODEL={model}",
                       explicit=build_dir is not None)


def load_vi(model: str = DEFAULT_MODEL, build_dir: Path | str | None = None) -> ModuleType:
    """The generated VI of ``model`` alone (``virhc_vi_<model>``); every build compiles every
    shipped model's, so the default tree is make build's."""
    build = Path(build_dir) if build_dir is not None else default_build_dir(DEFAULT_MODEL)
    return load_module(f"virhc_vi_{model}", build, "any host build")
