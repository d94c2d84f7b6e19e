"""virhc codegen: symbolic mechanical models, their midpoint VI, and the C emitter.

The single source of truth for the discrete dynamics: ``generated_c/`` is written
from here (``python -m codegen``) and the Python API evaluates the very same
CasADi functions.
"""
from .api import NEWTON_MAX_ITER, NEWTON_TOL, DiscreteModel, VIStepError, load_model
from .model import MechanicalModel
from .models import MODELS, get_model
from .version import GENERATOR_VERSION

__all__ = ["GENERATOR_VERSION", "NEWTON_MAX_ITER", "NEWTON_TOL", "DiscreteModel",
           "MechanicalModel", "MODELS", "VIStepError", "get_model", "load_model"]
