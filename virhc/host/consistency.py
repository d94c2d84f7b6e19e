"""Is the estimator's noise model right? The normalized innovation squared (NIS) it reports.

For a filter whose noise model matches the plant, each fused measurement's NIS
``e' S^-1 e`` (TELEMETRY ``nis``) is chi-square distributed with as many degrees of freedom as
the measurement has components, independently from tick to tick. So over ``n`` fused ticks
``n * mean`` is chi-square with ``n * dof`` degrees of freedom: a mean outside that
distribution's central 95 % says the filter believes its prediction (or the sensor) more than
it should (mean above the band) or less (below). Bar-Shalom, Li and Kirubarajan's test.
"""
from __future__ import annotations


import numpy as np
from scipy.stats import chi2


#: Why a run's NIS is not judged when its plant measures exactly.
EXACT_MEASUREMENTS = ("the plant measures exactly, so the NIS only mirrors the noise the filter assumes "
                      "(judged where the scenario has sensor noise)")


def nis_summary(nis: np.ndarray, dof: int, measurement_noise: bool = True) -> dict:
    """The mean NIS of the fused ticks (NaN entries: nothing fused), its 95 % band for a
    consistent filter and the verdict; ``consistent`` is None without fused ticks, and when the
    plant has no ``measurement_noise`` (the test then says nothing: ``not_judged`` says why)."""
    fused = np.asarray(nis, dtype=float)
    fused = fused[np.isfinite(fused)]
    n = len(fused)
    if n == 0:
        return {"fused": 0, "dof": dof, "mean": None, "band95": None, "consistent": None,
                "share_above_p95": None}
    lo, hi = (chi2.ppf(p, n * dof) / n for p in (0.025, 0.975))
    mean = float(fused.mean())
    judged = {} if measurement_noise else {"not_judged": EXACT_MEASUREMENTS}
    return {"fused": n, "dof": dof, "mean": mean, "band95": [float(lo), float(hi)],
            "consistent": bool(lo <= mean <= hi) if measurement_noise else None, **judged,
            # a single tick's 95 % point: about 5 % of the ticks above it when consistent
            "share_above_p95": float(np.mean(fused > chi2.ppf(0.95, dof)))}


def describe(s: dict) -> str:
    """One line for a run's printed summary."""
    if not s["fused"]:
        return "no measurement fused"
    if s.get("not_judged"):
        return f"mean {s['mean']:.2f} over {s['fused']} fused, not judged: {s['not_judged']}"
    verdict = "consistent" if s["consistent"] else ("over-confident" if s["mean"] > s["band95"][1] else
                                                    "under-confident")
    return (f"mean {s['mean']:.2f} over {s['fused']} fused (dof {s['dof']}; 95 % band "
            f"{s['band95'][0]:.2f} .. {s['band95'][1]:.2f}): {verdict}")


__all__ = ["EXACT_MEASUREMENTS", "describe", "nis_summary"]
