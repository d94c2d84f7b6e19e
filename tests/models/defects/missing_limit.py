"""The crane without limits on its winch (r): allowed, so generation goes on, with a warning
naming the input."""
import dataclasses

from virhc.models.crane import CRANE

MODEL = dataclasses.replace(CRANE, name="crane_free_winch", limits={"xr": CRANE.limits["xr"]})
