"""Registry of models, by name: the shipped ones, and any model file loaded by path."""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from ..codegen.model import MechanicalModel
from .cartpole import CARTPOLE
from .crane import CRANE
from .crane3d import CRANE3D
from .pendcart import PENDCART

MODELS: dict[str, MechanicalModel] = {m.name: m for m in (CRANE, PENDCART, CRANE3D, CARTPOLE)}
# Models loaded from a file (``get_model("path/to/model.py")``), by name, so that later
# lookups by name (the Python API, the host) find them too.
_LOADED: dict[str, MechanicalModel] = {}


def is_model_path(name: str) -> bool:
    """A model file rather than a model name: ends in .py or names a directory."""
    return name.endswith(".py") or "/" in name


def load_model_file(path: str | Path) -> MechanicalModel:
    """The MechanicalModel a Python file defines: its ``MODEL``, or its only MechanicalModel."""
    path = Path(path)
    if not path.is_file():
        raise KeyError(f"model file {str(path)!r} not found")
    spec = importlib.util.spec_from_file_location(f"virhc_model_file_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # what dataclasses and pickle look a module up by
    try:
        spec.loader.exec_module(module)
    except ValueError as err:  # MechanicalModel's own checks: name the file they refused
        raise ValueError(f"model file {str(path)!r}: {err}") from None
    found = getattr(module, "MODEL", None)
    if not isinstance(found, MechanicalModel):
        models = [v for v in vars(module).values() if isinstance(v, MechanicalModel)]
        if len(models) != 1:
            raise KeyError(f"model file {str(path)!r} defines {len(models)} MechanicalModel objects; "
                           f"name the one to use MODEL")
        found = models[0]
    if found.name in MODELS and MODELS[found.name] is not found:
        raise KeyError(f"model file {str(path)!r} defines {found.name!r}, the name of a shipped model")
    _LOADED[found.name] = found
    return found


def get_model(name: str) -> MechanicalModel:
    """The model called ``name`` (shipped or loaded before), or the one in file ``name``; a
    clear error lists the known ones."""
    if is_model_path(name):
        return load_model_file(name)
    try:
        return MODELS.get(name) or _LOADED[name]
    except KeyError:
        raise KeyError(f"unknown model {name!r}; known models: {', '.join(sorted(MODELS))} "
                       f"(or give the path of a model file)") from None
