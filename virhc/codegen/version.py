"""Version of the emitted C interface."""

#: Bumped whenever the emitted interface changes; the C++ runtime static_asserts it.
#: 3: ``<NAME>_PATH_CONSTRAINTS`` in every dims header, and a model with path constraints emits
#: ``path_constraint``, ``path_jacobian`` and ``path_hessian_w`` (virhc/codegen/path_constraints.py).
#: 4: every model emits ``cost_output``, ``cost_jacobian`` and ``cost_hessian_w`` after them, and its
#: dims header carries ``<NAME>_NYC`` and ``<NAME>_COST_OUTPUT_NAMES`` (virhc/codegen/cost_output.py).
GENERATOR_VERSION = 4
