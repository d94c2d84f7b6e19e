"""The crane whose built-in reference starts 1.6 m below the rail (r0 = 1.6), below the
output_range of ym (-0.45 m to 0.65 m): generation must refuse it, naming ym."""
import dataclasses

from virhc.codegen.model import ReferenceParam
from virhc.models.crane import CRANE

MODEL = dataclasses.replace(CRANE, name="crane_deep",
                            reference_params={**CRANE.reference_params,
                                              "r0": ReferenceParam(1.6, 1e-3, 5.0, "m", "string length at the start")})
