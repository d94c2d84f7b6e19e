"""Description of a mechanical system for the midpoint variational integrator.

A model names its configuration variables (dynamic ones are integrated, kinematic
ones are prescribed inputs), its parameters with default values, and gives three
symbolic callables built from CasADi expressions:

* ``lagrangian(q, qdot, prm)``: scalar L = T - V over all configurations,
* ``constraints(q, prm)``: holonomic constraints h(q) = 0 (None or left out: none),
* ``forces(q, qdot, prm)``: generalized forces on the dynamic configurations (None or left
  out: none); a model
  with force inputs (``force_inputs``: names of forces or torques a motor applies) gets
  ``forces(q, qdot, prm, f)`` with ``f`` the dict of those inputs.

The input of a step is ``u = [kinematic configurations at the next step, force inputs
held over the step]``: a model may have either kind or both.

``prm`` is a dict from parameter name to a CasADi symbol, so the same
description yields code where parameters are run-time inputs.
Nothing here is specific to one system: the VI in :mod:`virhc.codegen.vi` is built
from any ``MechanicalModel``.

Optional facts for the controller around the VI (all have defaults, so a minimal
model still works; docs/models.md explains each one):

* ``limits``: per input, its range, speed and acceleration limits (:class:`KinematicLimits`;
  for a force input: force range and rate limit; default: unlimited);
* ``measured``: configuration name -> default measurement noise std, in ``q``'s
  order (default: every configuration, std 0);
* ``output`` / ``output_names``: the tracked output ``y = output(q, prm)``
  (default: the dynamic configurations);
* ``reference_cost`` / ``reference_guess``: the reference map. A reference
  ``y_ref`` becomes the configuration minimizing ``reference_cost(q, prm)``
  subject to ``output(q) = y_ref`` and ``constraints(q) = 0``; Newton on its KKT
  system starts from ``reference_guess(y_ref, prm)`` (defaults: ``|q|^2 / 2`` and
  ``q = 0``);
* ``rest_output``: the output at which the system rests, as a function of the
  parameters; the rest configuration is the reference map there (default 0);
* ``builtin_reference`` / ``reference_params``: the model's built-in reference of the
  output, ``y(t) = builtin_reference(t, r, prm)`` with named reference parameters ``r``
  (:class:`ReferenceParam`: default and accepted range, CONFIGURE ``reference`` carries
  them). Default: hold ``rest_output`` plus an offset per output (``offset_<y>``, 0);
* ``workspace``: plausibility bounds per configuration (default: a kinematic
  configuration's position limits widened by the firmware's plausibility margin, else
  unbounded);
* ``units`` / ``meanings``: unit and one-line meaning of every configuration and
  parameter (default: empty);
* ``path_constraints``: inequalities ``c(q, u, prm) <= 0`` on each stage's configuration and
  input (:class:`PathConstraints`: the function, a name and a scale per entry), which RHC keeps
  by barriers when its constraints are on (CONFIGURE flags input_bounds; docs/constraints.md).
  Default: none;
* ``cost_output``: the output the optimizer's output cost ``1/2 |y(x, u) - y_ref|_W^2`` weighs
  (:class:`CostOutput`: a function of the VI state and the input, and a name per entry; CONFIGURE
  ``y_weight`` / ``y_weight_terminal`` are W's and W_N's diagonals). Default: the tracked output
  ``output(q)``.
"""
from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from typing import Callable, Dict, Optional, Sequence, Tuple

import casadi as ca

Expr = ca.SX
ParamDict = Dict[str, ca.SX]


def _info_text_size(field: str) -> int:
    from .protocol.catalog import SCHEMA

    return int(SCHEMA.message("INFO").field(field).count)


INFO_NAME_CHARS = _info_text_size("model_name")

def _plausible_margin() -> float:
    from .protocol.catalog import PLAUSIBLE_MARGIN as margin

    return float(margin.value)


def _params_range():
    from .protocol.catalog import SCHEMA

    return SCHEMA.message("CONFIGURE").field("params").range


PLAUSIBLE_MARGIN = _plausible_margin()  # the firmware's too (INFO plausible_margin_m)
INFO_PARAM_NAMES_CHARS = _info_text_size("param_names")


@dataclass(frozen=True)
class KinematicLimits:
    """What an actuator can do with one kinematic configuration (in its units).

    The values are checked where the model names the input they belong to
    (:meth:`check`, called by :class:`MechanicalModel`), so a refusal can say which one."""

    min: float = -math.inf
    max: float = math.inf
    speed: float = math.inf  # |d/dt| limit
    accel: float = math.inf  # |d2/dt2| limit (documentation / planning only for now)

    def check(self, what: str) -> None:
        """Raise ValueError, naming ``what`` (e.g. "model 'crane': limits of input 'r'"), unless
        the values are numbers, min < max and the speed and acceleration limits are positive."""
        values = (self.min, self.max, self.speed, self.accel)
        if not all(isinstance(v, (int, float)) and not math.isnan(v) for v in values):
            raise ValueError(f"{what} must be numbers, not NaN, got {self}")
        if not self.min < self.max:
            raise ValueError(f"{what} need min < max, got [{self.min}, {self.max}]")
        if not (self.speed > 0 and self.accel > 0):
            raise ValueError(f"{what}: speed and acceleration limits must be positive, got speed "
                             f"{self.speed}, accel {self.accel}")


@dataclass(frozen=True)
class ReferenceParam:
    """One parameter of the built-in reference: its default and the range CONFIGURE accepts."""

    default: float
    min: float
    max: float
    unit: str = ""
    meaning: str = ""

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) for v in (self.default, self.min, self.max)):
            raise ValueError(f"reference parameter bounds and default must be finite, got {self}")
        if not self.min <= self.default <= self.max:
            raise ValueError(f"reference parameter default {self.default} outside [{self.min}, {self.max}]")


@dataclass(frozen=True)
class PathConstraints:
    """Inequalities ``c(q, u, prm) <= 0`` a plan must keep at every stage.

    ``function(q, u, prm)`` returns one expression per constraint from the stage's
    configurations ``q`` (``nq``, dynamic first), its input ``u`` (kinematic configurations at
    the next step, then force inputs) and the parameter dict; with ``state=True`` it is
    ``function(x, u, prm)`` of the whole VI state ``x = [q, p, v]`` (momenta of the dynamic
    configurations, velocities of the kinematic ones). ``names`` identifies each entry
    (C macros, diagnostics); ``scales`` is each entry's size of a meaningful margin in its
    units: the barrier works on the normalized slack ``z = -c / scale`` (1 is one scale inside).
    """

    function: Callable[[Expr, Expr, ParamDict], Expr]
    names: Sequence[str]
    scales: Sequence[float]
    state: bool = False

    def __post_init__(self) -> None:
        names, scales = tuple(self.names), tuple(float(s) for s in self.scales)
        if not names:
            raise ValueError("path_constraints needs at least one constraint (leave it None for none)")
        bad = [n for n in names if not (isinstance(n, str) and n.isidentifier())]
        if bad:
            raise ValueError(f"path constraint names must be identifiers, got {bad}")
        if len(set(n.upper() for n in names)) != len(names):
            raise ValueError(f"path constraint names must be unique (ignoring case), got {list(names)}")
        if len(scales) != len(names):
            raise ValueError(f"path constraints {list(names)}: {len(scales)} scales for {len(names)} names")
        for n, s_ in zip(names, scales):
            if not (math.isfinite(s_) and s_ > 0):
                raise ValueError(f"path constraint {n!r}: scale must be finite and > 0, got {s_!r}")
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "scales", scales)


@dataclass(frozen=True)
class CostOutput:
    """The output ``y = function(x, u, prm)`` the optimizer's output cost weighs.

    ``x = [q (nq, dynamic first), p (the dynamic configurations' momenta), v (the kinematic
    configurations' velocities)]`` is the VI state of one stage and ``u`` its input (kinematic
    configurations at the next step, then force inputs); ``prm`` the parameter dict. ``names``
    identifies each entry. The cost's reference is this output along the reference trajectory
    (docs/models.md), so an entry that is a tracked output is held to the output reference.
    """

    function: Callable[[Expr, Expr, ParamDict], Expr]
    names: Sequence[str]

    def __post_init__(self) -> None:
        names = tuple(self.names)
        if not names:
            raise ValueError("cost_output needs at least one entry (leave it None for the tracked output)")
        bad = [n for n in names if not (isinstance(n, str) and n.isidentifier())]
        if bad:
            raise ValueError(f"cost output names must be identifiers, got {bad}")
        if len(set(n.upper() for n in names)) != len(names):
            raise ValueError(f"cost output names must be unique (ignoring case), got {list(names)}")
        object.__setattr__(self, "names", names)


@dataclass(frozen=True)
class MechanicalModel:
    """An immutable description of a mechanical system (see module docstring)."""

    name: str
    dynamic: Sequence[str]
    kinematic: Sequence[str]
    params: Dict[str, float]
    lagrangian: Callable[[Expr, Expr, ParamDict], Expr]
    # None: no holonomic constraint; no generalized force.
    constraints: Optional[Callable[[Expr, ParamDict], Expr]] = None
    forces: Optional[Callable[..., Expr]] = None
    description: str = ""
    # Reasonable ranges for random test points near operating conditions.
    notes: Dict[str, str] = field(default_factory=dict)
    # --- facts for the controller around the VI (see module docstring) ---
    limits: Dict[str, KinematicLimits] = field(default_factory=dict)
    measured: Optional[Dict[str, float]] = None
    output: Optional[Callable[[Expr, ParamDict], Expr]] = None
    output_names: Sequence[str] = ()
    reference_cost: Optional[Callable[[Expr, ParamDict], Expr]] = None
    reference_guess: Optional[Callable[[Expr, ParamDict], Expr]] = None
    rest_output: Optional[Callable[[ParamDict], Expr]] = None
    builtin_reference: Optional[Callable[[Expr, ParamDict, ParamDict], Expr]] = None
    reference_params: Dict[str, ReferenceParam] = field(default_factory=dict)
    workspace: Dict[str, Tuple[float, float]] = field(default_factory=dict)
    units: Dict[str, str] = field(default_factory=dict)
    meanings: Dict[str, str] = field(default_factory=dict)
    # Default controller tuning a client sends in CONFIGURE (not physics, so not in the hash):
    # q_diag, p_diag, proc_std per state, r_diag per input, meas_std per configuration, and
    # rate_hz and horizon (one value each: the control rate and RHC window, in steps, the
    # system needs; default 10 Hz and 15 steps).
    tuning: Dict[str, Tuple[float, ...]] = field(default_factory=dict)
    # Forces or torques an actuator applies, entering ``forces`` as its fourth argument.
    force_inputs: Sequence[str] = ()
    # Where a reference of each tracked output may sensibly go (the host's mouse reference
    # keeps the target in this box; default: the rest output +- 1). A host-side fact, so not
    # in the hash.
    output_range: Dict[str, Tuple[float, float]] = field(default_factory=dict)
    # Inequalities c(q, u, prm) <= 0 on every stage of a plan (PathConstraints; default: none).
    path_constraints: Optional[PathConstraints] = None
    # Bounds on components of the VI state (a configuration, p_<dynamic>, v_<kinematic>):
    # name -> (lo, hi) or (lo, hi, scale), either bound may be infinite. Kept on every stage of a
    # plan as path constraints <name>_max = x - hi <= 0 and <name>_min = lo - x <= 0.
    state_bounds: Dict[str, Tuple[float, ...]] = field(default_factory=dict)
    # The output the optimizer's output cost weighs (CostOutput; default: the tracked output).
    cost_output: Optional[CostOutput] = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.isidentifier() or not self.name.islower():
            raise ValueError(f"model name {self.name!r} must be a lower-case C identifier")
        # INFO carries the name and the parameter names in fixed-size text fields.
        if len(self.name) > INFO_NAME_CHARS:
            raise ValueError(f"model name {self.name!r} has {len(self.name)} characters, more than the "
                             f"{INFO_NAME_CHARS} INFO's model_name carries: give a shorter name")
        joined = ",".join(self.params)
        if len(joined) > INFO_PARAM_NAMES_CHARS:
            raise ValueError(f"model {self.name!r}: parameter names {joined!r} take {len(joined)} characters "
                             f"comma-separated; INFO carries at most {INFO_PARAM_NAMES_CHARS}")
        names = list(self.dynamic) + list(self.kinematic) + list(self.force_inputs) + list(self.params)
        if len(set(names)) != len(names):
            raise ValueError(f"model {self.name!r}: configuration, input and parameter names must be unique")
        # The C macros upper-case the names (<NAME>_PRM_M for m): two names that differ only in
        # case would define one macro twice.
        for family in (list(self.dynamic) + list(self.kinematic), self.inputs, list(self.params)):
            upper = [n.upper() for n in family]
            clash = sorted({n for n in family if upper.count(n.upper()) > 1})
            if clash:
                raise ValueError(f"model {self.name!r}: names {clash} differ only in case; the generated "
                                 f"C macros upper-case them")
        if "dt" in self.params:
            raise ValueError(f"model {self.name!r}: 'dt' is reserved for the time step")
        if not self.dynamic:
            raise ValueError(f"model {self.name!r} needs at least one dynamic configuration")
        if not list(self.kinematic) + list(self.force_inputs):
            raise ValueError(f"model {self.name!r} needs an input: a kinematic configuration or a force input")
        if self.force_inputs and self.forces is None:
            raise ValueError(f"model {self.name!r}: force inputs {list(self.force_inputs)} need forces(q, qdot, p, f), "
                             f"which says where they act")
        where = f"model {self.name!r}"
        configs = set(self.configs)
        for what, keys, allowed in (("limits", self.limits, set(self.inputs)),
                                    ("measured", self.measured or {}, configs),
                                    ("workspace", self.workspace, configs),
                                    ("output_range", self.output_range, set(self.outputs)),
                                    ("units", self.units, set(self._described_names())),
                                    ("meanings", self.meanings, set(self._described_names()))):
            unknown = sorted(set(keys) - allowed)
            if unknown:
                raise ValueError(f"{where}: {what} names unknown {unknown}; allowed: {sorted(allowed)}")
        for n, lim in self.limits.items():
            if not isinstance(lim, KinematicLimits):
                raise ValueError(f"{where}: limits of input {n!r} must be a KinematicLimits, got {lim!r}")
            lim.check(f"{where}: limits of input {n!r}")
        if self.cost_output is not None and not isinstance(self.cost_output, CostOutput):
            raise ValueError(f"{where}: cost_output must be a CostOutput, got {type(self.cost_output).__name__}")
        sizes = {"q_diag": self.nx, "p_diag": self.nx, "proc_std": self.nx, "r_diag": self.nu,
                 "meas_std": self.nq, "rate_hz": 1, "horizon": 1,
                 "y_weight": self.ny_cost, "y_weight_terminal": self.ny_cost}
        for key, values in self.tuning.items():
            if key not in sizes:
                raise ValueError(f"{where}: tuning names unknown {key!r}; allowed: {sorted(sizes)}")
            if len(values) != sizes[key] or not all(math.isfinite(v) and v >= 0 for v in values):
                raise ValueError(f"{where}: tuning {key} needs {sizes[key]} finite values >= 0, got {values}")
        for n, std in (self.measured or {}).items():
            if not (math.isfinite(std) and std >= 0):
                raise ValueError(f"{where}: measurement noise std of {n!r} must be finite and >= 0")
        if self.measured is not None and not self.measured:
            raise ValueError(f"{where}: at least one configuration must be measured")
        accepted = _params_range()
        for n, v in self.params.items():
            if not accepted.contains(float(v)):
                raise ValueError(f"{where}: parameter {n!r} = {v} is outside {accepted.text()}, the range CONFIGURE "
                                 f"params accepts (physical parameters are never negative)")
        for what, ranges in (("workspace", self.workspace), ("output_range", self.output_range)):
            for n, (lo, hi) in ranges.items():
                if not lo < hi:
                    raise ValueError(f"{where}: {what} of {n!r} needs lo < hi, got [{lo}, {hi}]")
        if (self.output is None) != (not self.output_names):
            raise ValueError(f"{where}: give output and output_names together")
        if self.output is not None:
            names = list(self.output_names)
            if len(set(names)) != len(names) or not all(n.isidentifier() for n in names):
                raise ValueError(f"{where}: output names must be unique identifiers")
            if self.output_fn_size() != len(names):
                raise ValueError(f"{where}: output has {self.output_fn_size()} entries "
                                 f"but {len(names)} names")
        if (self.builtin_reference is None) != (not self.reference_params):
            raise ValueError(f"{where}: give builtin_reference and reference_params together")
        for n in self.reference_params:
            if not n.isidentifier():
                raise ValueError(f"{where}: reference parameter name {n!r} must be an identifier")
        if self.path_constraints is not None:
            if not isinstance(self.path_constraints, PathConstraints):
                raise ValueError(f"{where}: path_constraints must be a PathConstraints, got "
                                 f"{type(self.path_constraints).__name__}")
            n_given = len(self.path_constraints.names)
            n_expr = int(self._user_path_expr(ca.SX.sym("x", self.nx), ca.SX.sym("u", self.nu),
                                              self.symbolic_params()[1]).numel())
            if n_expr != n_given:
                raise ValueError(f"{where}: path_constraints function has {n_expr} entries but "
                                 f"{n_given} names {list(self.path_constraints.names)}")
        for n, bound in self.state_bounds.items():
            if n not in self.state_names:
                raise ValueError(f"{where}: state_bounds names {n!r}, not a state component; the state is "
                                 f"{self.state_names}")
            if len(bound) not in (2, 3) or any(math.isnan(float(v)) for v in bound):
                raise ValueError(f"{where}: state bound of {n!r} must be (lo, hi) or (lo, hi, scale), got {bound!r}")
            lo, hi = float(bound[0]), float(bound[1])
            if not lo < hi or (math.isinf(lo) and math.isinf(hi)):
                raise ValueError(f"{where}: state bound of {n!r} needs lo < hi, one of them finite, got [{lo}, {hi}]")
            if len(bound) == 3 and not (math.isfinite(float(bound[2])) and float(bound[2]) > 0):
                raise ValueError(f"{where}: state bound of {n!r}: scale must be finite and > 0, got {bound[2]!r}")
        names = self.path_names
        if len(set(n.upper() for n in names)) != len(names):
            raise ValueError(f"{where}: path constraint names must be unique (ignoring case), got {names}")
        if self.cost_output is not None:
            n_expr = int(self.cost_output_expr(ca.SX.sym("x", self.nx), ca.SX.sym("u", self.nu),
                                               self.symbolic_params()[1]).numel())
            if n_expr != len(self.cost_output.names):
                raise ValueError(f"{where}: cost_output function has {n_expr} entries but "
                                 f"{len(self.cost_output.names)} names {list(self.cost_output.names)}")
        for s_ in list(self.units.values()) + list(self.meanings.values()) + [self.description]:
            if "\n" in s_ or '"' in s_ or "\\" in s_ or "*/" in s_:
                raise ValueError(f"{where}: units, meanings and description are one line "
                                 f"without quotes, backslashes or '*/': {s_!r}")

    @property
    def configs(self) -> list[str]:
        """All configuration names, dynamic first, as they appear in q."""
        return list(self.dynamic) + list(self.kinematic)

    @property
    def nd(self) -> int:
        return len(self.dynamic)

    @property
    def nk(self) -> int:
        return len(self.kinematic)

    @property
    def nx(self) -> int:
        """State size: configurations, momenta of the dynamic ones, velocities of the kinematic ones."""
        return self.nq + self.nd + self.nk

    @property
    def nq(self) -> int:
        return self.nd + self.nk

    @property
    def param_names(self) -> list[str]:
        """Names of the run-time parameter vector ``prm``: ``dt`` first, then the model's."""
        return ["dt"] + list(self.params)

    def symbolic_params(self) -> tuple[ca.SX, ParamDict]:
        """The parameter vector symbol and the name -> element dict the callables take."""
        prm = ca.SX.sym("prm", len(self.param_names))
        return prm, {n: prm[i] for i, n in enumerate(self.param_names)}

    def n_constraints(self) -> int:
        q = ca.SX.sym("q", self.nq)
        _, p = self.symbolic_params()
        return int(self.constraints_expr(q, p).numel())

    def constraints_expr(self, q: Expr, p: ParamDict) -> Expr:
        """The holonomic constraints ``h(q, prm)`` as a column (empty without)."""
        if self.constraints is None:
            return ca.SX(0, 1)
        return ca.vec(ca.SX(self.constraints(q, p)))

    # --- the controller facts, with their defaults resolved ---------------------
    def output_fn_size(self) -> int:
        q = ca.SX.sym("q", self.nq)
        _, p = self.symbolic_params()
        return int(ca.vec(self.output_expr(q, p)).numel())

    def output_expr(self, q: Expr, p: ParamDict) -> Expr:
        """The tracked output ``y = h(q, prm)`` (default: the dynamic configurations)."""
        if self.output is None:
            return q[:self.nd]
        return ca.vec(ca.SX(self.output(q, p)))

    @property
    def ny(self) -> int:
        return len(self.outputs)

    @property
    def outputs(self) -> list[str]:
        """Names of the tracked outputs."""
        return list(self.output_names) if self.output is not None else list(self.dynamic)

    def output_box(self, rest) -> list[tuple[float, float]]:
        """Per tracked output, where a reference may sensibly go: ``output_range``, else the
        rest output ``rest`` +- 1."""
        return [tuple(self.output_range.get(n, (float(r) - 1.0, float(r) + 1.0)))
                for n, r in zip(self.outputs, rest)]

    def reference_cost_expr(self, q: Expr, p: ParamDict) -> Expr:
        """The scalar the reference map minimizes (default ``|q|^2 / 2``)."""
        if self.reference_cost is None:
            return 0.5 * ca.dot(q, q)
        return ca.SX(self.reference_cost(q, p))

    def reference_guess_expr(self, y: Expr, p: ParamDict) -> Expr:
        """Where Newton on the reference map starts from (default ``q = 0``)."""
        if self.reference_guess is None:
            return ca.SX.zeros(self.nq)
        return ca.vec(ca.SX(self.reference_guess(y, p)))

    def rest_output_expr(self, p: ParamDict) -> Expr:
        """The output at rest for LQR as a function of parameters (default 0)."""
        if self.rest_output is None:
            return ca.SX.zeros(self.ny)
        return ca.vec(ca.SX(self.rest_output(p)))

    @property
    def reference_defaults(self) -> Dict[str, ReferenceParam]:
        """The built-in reference's parameters (default: an offset per output, 0)."""
        if self.builtin_reference is not None:
            return dict(self.reference_params)
        return {f"offset_{n}": ReferenceParam(0.0, -1e3, 1e3, self.units.get(n, ""),
                                              f"offset of {n} from its rest value")
                for n in self.outputs}

    def symbolic_reference_params(self) -> tuple[ca.SX, ParamDict]:
        """The reference parameter vector symbol and its name -> element dict."""
        names = list(self.reference_defaults)
        r = ca.SX.sym("r", len(names))
        return r, {n: r[i] for i, n in enumerate(names)}

    def builtin_reference_expr(self, t: Expr, r: ParamDict, p: ParamDict) -> Expr:
        """The built-in output reference at time ``t``."""
        if self.builtin_reference is None:
            return self.rest_output_expr(p) + ca.vertcat(*[r[f"offset_{n}"] for n in self.outputs])
        return ca.vec(ca.SX(self.builtin_reference(t, r, p)))

    @property
    def inputs(self) -> list[str]:
        """Input names in ``u``'s order: the kinematic configurations, then the force inputs."""
        return list(self.kinematic) + list(self.force_inputs)

    @property
    def nf(self) -> int:
        return len(self.force_inputs)

    @property
    def nu(self) -> int:
        return self.nk + self.nf

    def forces_expr(self, q: Expr, qdot: Expr, p: ParamDict, f: Expr | None = None) -> Expr:
        """Generalized forces on the dynamic configurations (with the force inputs ``f``)."""
        if self.forces is None:
            return ca.SX.zeros(self.nd)
        if not self.force_inputs:
            return ca.vec(ca.SX(self.forces(q, qdot, p)))
        f = ca.SX.sym("f", self.nf) if f is None else f
        named = {n: f[i] for i, n in enumerate(self.force_inputs)}
        return ca.vec(ca.SX(self.forces(q, qdot, p, named)))

    @property
    def state_names(self) -> list[str]:
        """The VI state's components: the configurations, p_<dynamic>, v_<kinematic>."""
        return self.configs + [f"p_{n}" for n in self.dynamic] + [f"v_{n}" for n in self.kinematic]

    def _bound_entries(self) -> list[tuple[str, int, float, float]]:
        """Each state bound's path constraint: (name, state index, sign, bound); c = sign (x_i - bound)."""
        out = []
        for n, bound in self.state_bounds.items():
            i, lo, hi = self.state_names.index(n), float(bound[0]), float(bound[1])
            if math.isfinite(hi):
                out.append((f"{n}_max", i, 1.0, hi))
            if math.isfinite(lo):
                out.append((f"{n}_min", i, -1.0, lo))
        return out

    def _bound_scale(self, n: str) -> float:
        bound = self.state_bounds[n]
        if len(bound) == 3:
            return float(bound[2])
        lo, hi = float(bound[0]), float(bound[1])
        # A tenth of the range, or of the one finite bound's size: the barrier's unit of margin.
        size = hi - lo if math.isfinite(lo) and math.isfinite(hi) else max(abs(lo if math.isfinite(lo) else hi), 1.0)
        return 0.1 * size

    @property
    def path_names(self) -> list[str]:
        """Every path constraint's name: the model's own, then one per finite state bound."""
        own = list(self.path_constraints.names) if self.path_constraints is not None else []
        return own + [e[0] for e in self._bound_entries()]

    @property
    def path_scales(self) -> list[float]:
        own = list(self.path_constraints.scales) if self.path_constraints is not None else []
        return own + [self._bound_scale(e[0].rsplit("_", 1)[0]) for e in self._bound_entries()]

    @property
    def npc(self) -> int:
        """Number of path constraints, state bounds included (0 without)."""
        return len(self.path_names)

    def _user_path_expr(self, x: Expr, u: Expr, p: ParamDict) -> Expr:
        pc = self.path_constraints
        if pc is None:
            return ca.SX(0, 1)
        return ca.vec(ca.SX(pc.function(x if pc.state else x[:self.nq], u, p)))

    def path_constraint_expr(self, x: Expr, u: Expr, p: ParamDict) -> Expr:
        """``c(x, u, prm)`` as a column: the model's path constraints, then its state bounds
        (empty without either)."""
        bounds = [sign * (x[i] - b) for _, i, sign, b in self._bound_entries()]
        return ca.vertcat(self._user_path_expr(x, u, p), *bounds)

    @property
    def cost_outputs(self) -> list[str]:
        """Names of the cost output's entries (default: the tracked outputs)."""
        return list(self.cost_output.names) if self.cost_output is not None else self.outputs

    @property
    def ny_cost(self) -> int:
        """Entries of the cost output (the length of CONFIGURE y_weight)."""
        return len(self.cost_outputs)

    def cost_output_expr(self, x: Expr, u: Expr, p: ParamDict) -> Expr:
        """The cost output ``y(x, u, prm)`` as a column (default: the tracked output at ``x[:nq]``)."""
        if self.cost_output is None:
            return self.output_expr(x[:self.nq], p)
        return ca.vec(ca.SX(self.cost_output.function(x, u, p)))

    def limit(self, name: str) -> KinematicLimits:
        """The limits of input ``name`` (unlimited if not given)."""
        if name not in self.inputs:
            raise KeyError(f"{name!r} is not an input of {self.name!r}")
        return self.limits.get(name, KinematicLimits())

    @property
    def measured_std(self) -> Dict[str, float]:
        """Measured configuration -> default noise std, in ``q``'s order."""
        given = {n: 0.0 for n in self.configs} if self.measured is None else self.measured
        return {n: float(given[n]) for n in self.configs if n in given}

    def plausible_bounds(self, name: str) -> Tuple[float, float]:
        """Plausibility bounds of configuration ``name``: beyond them a measurement is refused."""
        if name in self.workspace:
            lo, hi = self.workspace[name]
            return float(lo), float(hi)
        if name in self.kinematic:
            # Sensors and servos overshoot: the limits widened by the firmware's plausibility
            # margin (INFO plausible_margin_m), which it also applies to the configured limits.
            lim = self.limit(name)
            return float(lim.min) - PLAUSIBLE_MARGIN, float(lim.max) + PLAUSIBLE_MARGIN
        if name not in self.dynamic:
            raise KeyError(f"{name!r} is not a configuration of {self.name!r}")
        return -math.inf, math.inf

    def _described_names(self) -> list[str]:
        """Names that may carry a unit and a meaning: configurations, force inputs, parameters,
        outputs."""
        return (self.configs + list(self.force_inputs) + list(self.params)
                + [n for n in self.outputs if n not in self.configs])

    def _forces_text(self, q: Expr, qd: Expr, p: ParamDict) -> str:
        """The passive forces' line of the hash; a model without forces hashes as one whose
        forces are zero."""
        return str(self.forces_expr(q, qd, p) if self.forces is None else self.forces(q, qd, p))

    def _builtin_reference_text(self, p: ParamDict) -> str:
        t = ca.SX.sym("t")
        _, r = self.symbolic_reference_params()
        params = ",".join(f"{n}={v!r}" for n, v in self.reference_defaults.items())
        return params + "=" + str(self.builtin_reference_expr(t, r, p))

    def _path_constraints_text(self, p: ParamDict) -> list[str]:
        """The path constraints' line of the hash; none without them, so the hash of a model
        without path constraints is what it always was."""
        lines = []
        pc = self.path_constraints
        if pc is not None:
            # The configurations' symbol for c(q, u), as the hash always had it.
            arg = ca.SX.sym("x", self.nx) if pc.state else ca.SX.sym("q", self.nq)
            expr = ca.vec(ca.SX(pc.function(arg, ca.SX.sym("u", self.nu), p)))
            lines.append("path_constraints:" + ",".join(f"{n}/{s!r}" for n, s in zip(pc.names, pc.scales))
                         + ("(state)" if pc.state else "") + "=" + str(expr))
        if self.state_bounds:
            lines.append("state_bounds:" + ",".join(
                f"{n}/{self.state_names.index(n[:-4])}/{sign!r}/{b!r}/{s!r}"
                for (n, _, sign, b), s in zip(self._bound_entries(), self.path_scales[-len(self._bound_entries()):])))
        return lines

    def _cost_output_text(self, p: ParamDict) -> list[str]:
        """The cost output's line of the hash; none for the default (the tracked output, already
        hashed), so the hash of a model without its own cost output is what it always was."""
        if self.cost_output is None:
            return []
        expr = self.cost_output_expr(ca.SX.sym("x", self.nx), ca.SX.sym("u", self.nu), p)
        return ["cost_output:" + ",".join(self.cost_output.names) + "=" + str(expr)]

    def fingerprint(self, discretization: str = "vi") -> str:
        """A hash of the model's symbolic content, names, defaults and controller facts.

        CasADi prints expressions deterministically, so the hash changes exactly
        when the physics, the layout, a default, a limit, the output, the reference
        map, the measured set, a bound or a unit/meaning changes. A discretization
        other than the VI (virhc/codegen/discretizations.py) enters the hash too, so firmware
        stepping the model with RK4 never passes for the VI's; ``"vi"`` keeps the hash
        it always had.
        """
        q = ca.SX.sym("q", self.nq)
        qd = ca.SX.sym("qd", self.nq)
        y = ca.SX.sym("y", self.ny)
        _, p = self.symbolic_params()
        lim = [self.limit(n) for n in self.inputs]
        text = "\n".join([
            self.name,
            ",".join(self.dynamic), ",".join(self.kinematic),
            ",".join(f"{k}={v!r}" for k, v in self.params.items()),
            str(self.lagrangian(q, qd, p)),
            str(self.constraints_expr(q, p) if self.constraints is None else self.constraints(q, p)),
            self._forces_text(q, qd, p) if not self.force_inputs else
            "force_inputs:" + ",".join(self.force_inputs) + "=" + str(self.forces_expr(q, qd, p)),
            # Controller facts (since the model description carries them).
            "limits:" + ";".join(f"{n}={l.min!r},{l.max!r},{l.speed!r},{l.accel!r}"
                                 for n, l in zip(self.inputs, lim)),
            "measured:" + ",".join(f"{n}={v!r}" for n, v in self.measured_std.items()),
            "output:" + ",".join(self.outputs) + "=" + str(self.output_expr(q, p)),
            "reference_cost:" + str(self.reference_cost_expr(q, p)),
            "reference_guess:" + str(self.reference_guess_expr(y, p)),
            "rest_output:" + str(self.rest_output_expr(p)),
            "builtin_reference:" + self._builtin_reference_text(p),
            "workspace:" + ",".join(f"{n}={self.plausible_bounds(n)!r}" for n in self.configs),
            "units:" + ",".join(f"{n}={self.units.get(n, '')}" for n in self._described_names()),
            "meanings:" + "|".join(f"{n}={self.meanings.get(n, '')}"
                                   for n in self._described_names()),
        ] + self._path_constraints_text(p) + self._cost_output_text(p)
            + ([] if discretization == "vi" else [f"discretization:{discretization}"]))
        return hashlib.sha256(text.encode()).hexdigest()[:16]
