"""virhc codegen: symbolic mechanical models, their midpoint VI, and the C emitter.

The single source of truth for the discrete dynamics: ``generated_c/`` is written
from here (``python -m virhc codegen``) and the Python API evaluates the very same
CasADi functions.

The names below are loaded on first use (PEP 562): ``virhc.models`` imports
``virhc.codegen.model`` while ``virhc.codegen.api`` imports ``virhc.models``, so an eager
package import would be circular.
"""
from __future__ import annotations

import importlib

_EXPORTS = {
    "NEWTON_MAX_ITER": ".api", "NEWTON_TOL": ".api", "REFERENCE_MAX_ITER": ".api",
    "REFERENCE_TOL": ".api", "DiscreteModel": ".api", "ReferenceMapError": ".api",
    "VIStepError": ".api", "load_model": ".api",
    "KinematicLimits": ".model", "MechanicalModel": ".model", "PathConstraints": ".model",
    "ReferenceParam": ".model",
    "MODELS": "..models", "get_model": "..models",
    "GENERATOR_VERSION": ".version",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        try:  # a submodule: virhc.codegen.api, .vi, ... as attributes, as an eager package has them
            return importlib.import_module(f".{name}", __name__)
        except ModuleNotFoundError:
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    value = getattr(importlib.import_module(_EXPORTS[name], __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
