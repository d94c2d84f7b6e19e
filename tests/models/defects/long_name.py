"""A model whose name is longer than INFO's model_name field (16 characters): refused with a
message that names the limit, not a traceback."""
import dataclasses

from virhc.models.crane import CRANE

MODEL = dataclasses.replace(CRANE, name="crane_with_a_long_name")
