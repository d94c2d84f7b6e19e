"""The serial protocol as one description (``catalog.SCHEMA``) and what is generated from it.

``python -m codegen`` writes the C++ codec (``emit_cpp``), protocol.md's tables
(``emit_doc``) and the shared test vectors (``host.protocol_vectors``); the Python codec
(``host.protocol``) interprets the schema at import.
"""
from __future__ import annotations

from .catalog import SCHEMA
from .schema import MODEL_DEFAULT, EnumDef, Field, Member, Message, Range, Schema, resolve, with_field

__all__ = ["MODEL_DEFAULT", "SCHEMA", "EnumDef", "Field", "Member", "Message", "Range", "Schema",
           "model_defaults", "model_dims", "resolve", "with_field"]


def model_dims(model) -> dict[str, int]:
    """The protocol's array dimensions of a mechanical model (no symbolic work needed)."""
    return {"nq": model.nq, "nx": model.nq + model.nd + model.nk, "nu": model.nk, "np": len(model.params)}


def model_defaults(model) -> dict[str, tuple[float, ...]]:
    """The defaults of the fields whose default is the model's (MODEL_DEFAULT)."""
    return {"params": tuple(float(v) for v in model.params.values())}
