"""``substeps = "auto"``: the fewest VI steps per control interval that serve a run.

The smallest K (1..``max_substeps``) for which

1. the first window has a VI solution: the reference's inputs over the first ``horizon``
   intervals roll out from rest where the reference starts, every substep converging (what the
   firmware's cold start of RHC does before it optimizes), and
2. the one-interval prediction error is below :data:`AUTO_TOLERANCE`: along that rollout, the
   configuration after each interval differs from the one :data:`REFERENCE_SUBSTEPS` substeps
   predict from the same state and input by at most that much (in configuration units: m for a
   position, rad for an angle).

The check runs the Python twin of the firmware's interval map (virhc.codegen.substeps) with the
controller's model parameters, so it needs no target.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from virhc.codegen import VIStepError
from virhc.codegen.api import DiscreteModel
from virhc.codegen.model import MechanicalModel
from virhc.codegen.substeps import SubstepModel

#: The largest one-interval configuration error ``auto`` accepts [configuration units]: 5 mm, what
#: one VI step of the crane at 10 Hz (its Table 1 rate) is off by on the double-pendulum crane.
AUTO_TOLERANCE = 5e-3
#: Substeps of the fine integration the error is measured against.
REFERENCE_SUBSTEPS = 16
#: The firmware's default VIRHC_MAX_SUBSTEPS (INFO max_substeps): auto's largest K.
DEFAULT_MAX_SUBSTEPS = 8


@dataclass
class SubstepTrial:
    """One K tried: whether the window rolled out and its worst one-interval error."""

    substeps: int
    solved: bool
    error: float  # inf when a substep had no VI solution

    @property
    def ok(self) -> bool:
        return self.solved and self.error <= AUTO_TOLERANCE


def _interval_model(model: MechanicalModel, dt: float, k: int, params: dict) -> SubstepModel:
    return SubstepModel(DiscreteModel(model, dt / k, **params), k)


def first_window(model: MechanicalModel, rate_hz: float, horizon: int, params: dict, reference) -> np.ndarray:
    """The reference's configurations at the first ``horizon + 1`` ticks (the reference map of the
    built-in reference with parameters ``reference``)."""
    dm = DiscreteModel(model, 1.0 / rate_hz, **params)
    t = np.arange(horizon + 1) / rate_hz
    ys = np.asarray(dm.builtin_reference(t, np.asarray(reference, float))).reshape(len(t), -1)
    qs, warm = [], None
    for y in ys:
        warm = dm.reference_configuration(y, warm)
        qs.append(warm)
    return np.array(qs)


def try_substeps(model: MechanicalModel, rate_hz: float, qs: np.ndarray, params: dict, k: int) -> SubstepTrial:
    """Roll the window's reference inputs out with ``k`` substeps; the worst one-interval error."""
    dt = 1.0 / rate_hz
    coarse = _interval_model(model, dt, k, params)
    fine = _interval_model(model, dt, REFERENCE_SUBSTEPS, params)
    nq, nd, nf = model.nq, model.nd, model.nf
    x = coarse.rest_state(qs[0])
    worst = 0.0
    try:
        for q_next in qs[1:]:
            u = np.r_[q_next[nd:], np.zeros(nf)]
            x_next = coarse.step(x, u)
            worst = max(worst, float(np.max(np.abs(x_next[:nq] - fine.step(x, u)[:nq]))))
            x = x_next
    except VIStepError:
        return SubstepTrial(k, False, float("inf"))
    return SubstepTrial(k, True, worst)


def choose_substeps(model: MechanicalModel, rate_hz: float, horizon: int, params: dict, reference,
                    max_substeps: int = DEFAULT_MAX_SUBSTEPS) -> tuple[int, list[SubstepTrial]]:
    """The smallest K that passes (module docstring) and every trial made; ValueError when none
    up to ``max_substeps`` does, naming the best one."""
    qs = first_window(model, rate_hz, horizon, params, reference)
    trials = []
    for k in range(1, max_substeps + 1):
        trial = try_substeps(model, rate_hz, qs, params, k)
        trials.append(trial)
        if trial.ok:
            return k, trials
    solved = [t for t in trials if t.solved]
    best = min(solved, key=lambda t: t.error) if solved else None
    why = (f"K = {best.substeps} comes closest with a one-interval error of {best.error:.3g}" if best else
           "no K has a VI solution in the first window")
    raise ValueError(f"substeps auto: no K in 1..{max_substeps} predicts {model.name} at {rate_hz:g} Hz within "
                     f"{AUTO_TOLERANCE:g} ({why}); lower the rate or give substeps")
