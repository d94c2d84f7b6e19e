"""The crane with its string constraint stated twice (the second a multiple of the first):
generation must refuse it, naming constraint 1, instead of a plant that fails with "Singular
matrix" at run time."""
import dataclasses

import casadi as ca

from virhc.models.crane import CRANE


def _twice(q, p):
    h = ca.sqrt((q[0] - q[2]) ** 2 + (q[1] - p["h0"]) ** 2) - q[3]
    return ca.vertcat(h, 2.0 * h)


MODEL = dataclasses.replace(CRANE, name="crane_twice", constraints=_twice)
