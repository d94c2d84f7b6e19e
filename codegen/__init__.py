"""virhc codegen: symbolic mechanical models, their midpoint VI, and the C emitter.

The single source of truth for the discrete dynamics: ``generated_c/`` is written
from here (``python -m codegen``) and the Python API evaluates the very same
CasADi functions.
"""
from .api import (NEWTON_MAX_ITER, NEWTON_TOL, REFERENCE_MAX_ITER, REFERENCE_TOL, DiscreteModel,
                  ReferenceMapError, VIStepError, load_model)
from .model import KinematicLimits, MechanicalModel, ReferenceParam
from .models import MODELS, get_model
from .version import GENERATOR_VERSION

__all__ = ["GENERATOR_VERSION", "NEWTON_MAX_ITER", "NEWTON_TOL", "REFERENCE_MAX_ITER",
           "REFERENCE_TOL", "DiscreteModel", "KinematicLimits", "MechanicalModel", "ReferenceParam", "MODELS",
           "ReferenceMapError", "VIStepError", "get_model", "load_model"]
