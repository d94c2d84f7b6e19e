"""virhc: variational-integrator receding horizon control for embedded targets.

- :mod:`virhc.codegen`: a mechanical model's midpoint VI and its exact derivatives in CasADi,
  emitted as malloc-free C99; the protocol schema and its generators.
- :mod:`virhc.models`: the shipped models and the loader of a user's model file.
- :mod:`virhc.host`: the simulated plant, the serial protocol, closed loops, experiments.
- :func:`simulate` and :func:`load_run`: one closed loop from Python, and a saved run back.

The command line is ``virhc`` (or ``python -m virhc``).
"""
from __future__ import annotations

__all__ = ["Run", "__version__", "load_run", "package_version", "simulate"]


def package_version() -> str:
    """The installed distribution's version, else (a checkout never installed) pyproject.toml's."""
    import re
    from importlib import metadata

    try:
        return metadata.version("virhc")
    except metadata.PackageNotFoundError:
        from .paths import SOURCE_ROOT

        pyproject = SOURCE_ROOT / "pyproject.toml"
        found = re.search(r'^version\s*=\s*"([^"]+)"', pyproject.read_text(), re.M) if pyproject.is_file() else None
        return found.group(1) if found else "unknown"


def __getattr__(name: str):
    if name == "__version__":
        return package_version()
    # The API pulls in NumPy, pandas and the host; `import virhc` alone stays cheap.
    if name in ("Run", "load_run", "simulate"):
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'virhc' has no attribute {name!r}")
