"""Registry of shipped models, by name."""
from ..model import MechanicalModel
from .crane import CRANE
from .pendcart import PENDCART

MODELS: dict[str, MechanicalModel] = {m.name: m for m in (CRANE, PENDCART)}


def get_model(name: str) -> MechanicalModel:
    """The shipped model called ``name``; a clear error lists the known ones."""
    try:
        return MODELS[name]
    except KeyError:
        raise KeyError(f"unknown model {name!r}; known models: {', '.join(sorted(MODELS))}") from None
