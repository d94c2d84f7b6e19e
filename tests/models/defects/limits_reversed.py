"""The crane with its winch's limits given in the wrong order (min > max): refused with a
message that names the input r."""
import dataclasses

from virhc.codegen.model import KinematicLimits
from virhc.models.crane import CRANE

MODEL = dataclasses.replace(CRANE, name="crane_reversed",
                            limits={**CRANE.limits, "r": KinematicLimits(min=1.2, max=0.3, speed=2.0)})
