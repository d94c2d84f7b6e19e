"""The crane with a winch of at most 0.8 m of string, resting 1 m below the rail: its rest
configuration needs more string than the winch has. Generation must refuse it, naming the
input r."""
import dataclasses

from virhc.codegen.model import KinematicLimits
from virhc.models.crane import CRANE

MODEL = dataclasses.replace(CRANE, name="crane_short",
                            limits={**CRANE.limits, "r": KinematicLimits(min=0.3, max=0.8, speed=2.0, accel=20.0)})
