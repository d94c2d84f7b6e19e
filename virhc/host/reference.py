"""A model's built-in reference on the host: the same generated functions the firmware runs.

The output reference is the model's ``builtin_reference`` (for the crane, the paper's
superellipse traced by the payload), and the configurations follow by the model's reference
map (for the crane, the inverse kinematics ``xr = xm, r = h0 - ym``), so host-side metrics and
plots use exactly what the controller tracked.
"""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from virhc.codegen.api import DiscreteModel, ReferenceMapError
from virhc.codegen.model import MechanicalModel
from virhc.models import CRANE


class BuiltinReference:
    """The built-in reference of ``model`` at parameters ``params`` and reference parameters
    ``reference`` (defaults: the model's)."""

    def __init__(self, model: MechanicalModel = CRANE, reference: Sequence[float] | None = None,
                 params: Mapping[str, float] | None = None):
        self.model = model
        self._dm = DiscreteModel(model, 0.1, **dict(params or {}))  # the reference does not depend on dt
        defaults = [p.default for p in model.reference_defaults.values()]
        self.reference = np.asarray(defaults if reference is None else reference, dtype=float)

    def output(self, t) -> np.ndarray:
        """Output reference at time(s) ``t``; shape (..., ny)."""
        t = np.asarray(t, dtype=float)
        ys = np.asarray(self._dm.builtin_reference(t.reshape(-1), self.reference)).reshape(-1, self.model.ny)
        return ys.reshape(*t.shape, self.model.ny)

    def configs(self, t) -> np.ndarray:
        """Reference configurations at time(s) ``t`` by the reference map; shape (..., nq)."""
        return self.configs_of(self.output(t))

    def configs_of(self, ys) -> np.ndarray:
        """The reference map of outputs ``ys`` (..., ny); shape (..., nq)."""
        ys = np.asarray(ys, dtype=float)
        flat = ys.reshape(-1, self.model.ny)
        qs, guess = np.empty((len(flat), self.model.nq)), None
        for i, y in enumerate(flat):  # each from the model's guess, else from its neighbour
            try:
                qs[i] = self._dm.reference_configuration(y)
            except ReferenceMapError:
                if guess is None:
                    raise
                qs[i] = self._dm.reference_configuration(y, guess)
            guess = qs[i]
        return qs.reshape(*ys.shape[:-1], self.model.nq)

    # The crane's names for the same: its output is the payload position.
    payload = output


def Superellipse(rx=None, ry=None, n=None, tper=None, r0=None, h0=None) -> BuiltinReference:
    """The crane's built-in reference with the given superellipse parameters and rail height."""
    given = dict(zip(CRANE.reference_defaults, (rx, ry, n, tper, r0)))
    reference = [given[k] if given[k] is not None else p.default for k, p in CRANE.reference_defaults.items()]
    return BuiltinReference(CRANE, reference, None if h0 is None else {"h0": h0})
