"""The serial protocol as one description (``catalog.SCHEMA``) and what is generated from it.

``python -m virhc codegen`` writes the C++ codec (``emit_cpp``), protocol.md's tables
(``emit_doc``) and the shared test vectors (``virhc.host.protocol_vectors``); the Python codec
(``virhc.host.protocol``) interprets the schema at import.
"""
from __future__ import annotations

from .catalog import SCHEMA
from .schema import MODEL_DEFAULT, EnumDef, Field, Member, Message, Range, Schema, resolve, with_field

__all__ = ["MODEL_DEFAULT", "SCHEMA", "EnumDef", "Field", "Member", "Message", "Range", "Schema",
           "model_defaults", "model_dims", "resolve", "with_field"]


def model_dims(model) -> dict[str, int]:
    """The protocol's array dimensions of a mechanical model (no symbolic work needed)."""
    return {"nq": model.nq, "nx": model.nq + model.nd + model.nk, "nu": model.nu, "np": len(model.params),
            "ny": model.ny, "nr": len(model.reference_defaults), "nyc": model.ny_cost}


#: The output weight rule's share of an output's range whose error costs 1 (docs/models.md).
OUTPUT_WEIGHT_SHARE = 0.01


def output_weight_rule(model) -> tuple[float, ...]:
    """Output weights for a model whose tuning gives neither ``q_diag`` nor ``y_weight``: per entry
    of the cost output ``1 / (OUTPUT_WEIGHT_SHARE * width)^2``, with ``width`` the tracked output's
    ``output_range`` (the rest output +- 1 without one; an entry of a declared cost output that is no
    tracked output: width 2), so an error of 1 % of where the output may go costs as much as a unit
    error of every state under the neutral ``q_diag`` of ones (the output then dominates the neutral
    state cost, as a model that states only its output wants)."""
    boxes = dict(zip(model.outputs, model.output_box([0.0] * model.ny)))
    widths = [boxes[n][1] - boxes[n][0] if n in boxes else 2.0 for n in model.cost_outputs]
    return tuple(1.0 / (OUTPUT_WEIGHT_SHARE * w) ** 2 for w in widths)


def model_defaults(model) -> dict[str, tuple[float, ...]]:
    """The defaults of the fields whose default is the model's (MODEL_DEFAULT): its physical
    parameters, its actuator limits (per input min, max, then per input the speed), its
    built-in reference's parameters and its tuning; what the model leaves out gets a neutral value
    (the output weights: :func:`output_weight_rule` when the tuning weighs neither the state nor the
    output, else 0; the terminal output weights: the running ones)."""
    dims = model_dims(model)
    lim = [model.limit(n) for n in model.inputs]
    # An unlimited actuator gets the widest limits CONFIGURE accepts (the schema's segments).
    (_, position), (_, speed) = SCHEMA.message("CONFIGURE").field("limits").segments
    # A kinematic input's limits also lie within its plausibility bounds (the firmware refuses
    # others: a measurement outside them could never be checked).
    bounds = [model.plausible_bounds(n) if n in model.kinematic else (position.lo, position.hi)
              for n in model.inputs]
    limits = tuple(v for l, (lo, hi) in zip(lim, bounds)
                   for v in (max(l.min, position.lo, lo), min(l.max, position.hi, hi)))
    limits += tuple(min(l.speed, speed.hi) for l in lim)
    measured = model.measured_std
    neutral = {
        "q_diag": (1.0,) * dims["nx"], "p_diag": (1.0,) * dims["nx"], "r_diag": (0.1,) * dims["nu"],
        "y_weight": (0.0,) * dims["nyc"], "y_weight_terminal": (0.0,) * dims["nyc"],
        "proc_std": (1e-3,) * dims["nx"],
        "meas_std": tuple(max(measured.get(n, 1e-3), 1e-9) for n in model.configs),
    }
    neutral["rate_hz"], neutral["horizon"] = (10.0,), (15.0,)
    if "q_diag" not in model.tuning and "y_weight" not in model.tuning:
        neutral["y_weight"] = output_weight_rule(model)
    neutral["y_weight_terminal"] = tuple(model.tuning.get("y_weight", neutral["y_weight"]))
    tuned = {key: tuple(float(v) for v in model.tuning.get(key, values)) for key, values in neutral.items()}
    reference = tuple(float(v.default) for v in model.reference_defaults.values())
    return {"params": tuple(float(v) for v in model.params.values()), "limits": limits,
            "reference": reference, **tuned}
