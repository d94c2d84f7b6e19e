"""Run metrics: tracking error and the paper's normed cost.

``normed_cost`` (README): the optimization cost J of the run's *true*
trajectory against the reference, with the run's own weights, divided by the
number of points M + 1 (the paper normalizes by the number of points because
it differs between rates):

    normed_cost = ( sum_{k=0}^{M-1} [ 1/2 |x_k - xref_k|_Q^2 + 1/2 |u_k - uref_k|_R^2 ]
                    + 1/2 |x_M - xref_M|_P^2 ) / (M + 1)

``x_k`` is the plant's true state at tick k in the controller's coordinates
(configurations, continuous momentum of the payload, kinematic velocities),
``u_k`` the kinematic configuration commanded for tick k+1, ``xref_k`` the
reference configurations with zero momenta and velocities and ``uref_k`` the
reference kinematic configuration at tick k+1.
"""
from __future__ import annotations

import numpy as np


def reference_configs(settings, times, points=None) -> np.ndarray:
    """Reference configurations at ``times``: the built-in reference, or the streamed points
    (linearly interpolated, held at the ends), through the model's reference map."""
    from .reference import Superellipse

    ref = Superellipse(*settings.superellipse, h0=settings.h0)
    if points is None:
        return ref.configs(times)
    ys = np.stack([np.interp(times, points[:, 0], points[:, 1 + i]) for i in range(points.shape[1] - 1)], axis=-1)
    return ref.configs_of(ys)


def normed_cost(settings, x_true: np.ndarray, u_cmd: np.ndarray, q_ref: np.ndarray) -> float:
    """See the module docstring; ``x_true`` (M+1, 8), ``u_cmd`` (M, 2), ``q_ref`` (M+1, 4)."""
    Q, R, P = settings.weights()
    xref = np.zeros_like(x_true)
    xref[:, :4] = q_ref
    dx = x_true - xref
    du = u_cmd - q_ref[1:, 2:]
    running = np.einsum("ki,ij,kj->", dx[:-1], Q, dx[:-1]) + np.einsum("ki,ij,kj->", du, R, du)
    total = 0.5 * (running + dx[-1] @ P @ dx[-1])
    return float(total / len(x_true))


def tracking_errors(payload: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """Distance of the true payload from its reference at every tick [m]."""
    return np.linalg.norm(payload - q_ref[:, :2], axis=1)


def stats(values) -> dict:
    v = np.asarray(list(values), dtype=float)
    if v.size == 0:
        return {"median": None, "p99": None, "max": None, "min": None, "mean": None, "std": None}
    return {"median": float(np.median(v)), "p99": float(np.percentile(v, 99)), "max": float(v.max()),
            "min": float(v.min()), "mean": float(v.mean()), "std": float(v.std())}
