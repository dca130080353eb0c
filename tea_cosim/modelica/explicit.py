"""Solve a flat Modelica DAE into an explicit ODE with CasADi.

A flat model gives one residual per equation, ``0 = r(der(x), x, alg, u, p)``. Compilers sort such systems
into blocks (BLT); the plant here is causal after flattening, so almost every block is a single equation
that is affine in a single unknown, solved by ``w = -r(w=0) / (dr/dw)``. A block left over (an algebraic
loop) is solved symbolically when it is affine in its unknowns; a nonlinear loop is an error, since the FMU
has no Newton solver.

The result are CasADi functions of the states ``x``, inputs ``u`` and free parameters ``p``:
``rhs(x, u, p) -> der(x)``, ``algebraics(x, u, p) -> alg`` and ``checks(p) -> asserts``, and for Model
Exchange their event-aware forms (see :func:`freeze_relations`).

Why event indicators rather than continuous flags: the flags (``detached = damage >= 1`` ...) are Booleans,
which FMI 2.0 only allows as discrete variables, and the same thresholds switch the right-hand side itself
(the leaf's load path ends when the petiole breaks, the blade tears or the leaf slides out). An integrator that
steps over such a switch blindly loses accuracy at the one instant the study cares about. So, as a Modelica
compiler does, every relation of states or inputs becomes a zero-crossing function: during continuous
integration the relation keeps the value it had at the last event, the importer's root finder locates the
crossing, and the new value is taken in event mode. The Co-Simulation slave evaluates the relations as they
are (its fixed-step RK4 has no root finding), which is exactly what ``rhs`` does.
"""

from dataclasses import dataclass

import casadi as ca

from .flatten import ASSERT_PREFIX

__all__ = ["ExplicitModel", "make_explicit", "ModelStructureError", "freeze_relations"]


class ModelStructureError(ValueError):
    """The flat model cannot be put in explicit form (unbalanced, nonlinear loop, index > 1)."""


@dataclass
class ExplicitModel:
    """Explicit form of a flat model.

    Attributes
    ----------
    name : str
        Name of the flat model it was made from.
    states, inputs, parameters, algebraics : list of FlatVariable
        ``parameters`` holds only the free (numeric) ones; parameters bound to expressions are computed.
    calculated : list of FlatVariable
        Parameters defined by expressions of other parameters.
    rhs : casadi.Function
        ``(x[n_x], u[n_u], p[n_p]) -> xdot[n_x]``.
    algebraics_fn : casadi.Function
        ``(x, u, p) -> alg[n_alg]`` in the order of ``algebraics``.
    calculated_fn : casadi.Function
        ``p -> calc[n_calc]``: the values of ``calculated`` (in that order) from the free parameters.
    checks : casadi.Function
        ``p -> ok[n_asserts]``, 1 where the assert holds.
    asserts : list of (str, str)
        Names and messages of the lifted asserts.
    rhs_frozen : casadi.Function
        ``(x, u, p, m[n_z]) -> xdot``: ``rhs`` with every relation of states or inputs replaced by its value
        ``m`` held since the last event (Model Exchange).
    algebraics_frozen : casadi.Function
        ``(x, u, p, m) -> alg``, the same for the algebraics (so the Boolean flags change only at events).
    events : casadi.Function
        ``(x, u, p, m) -> (z[n_z], m_now[n_z], scale[n_z])``: the zero-crossing functions (relation ``k``,
        as first met, is true where ``z[k] < 0``), the relations' current values, and the magnitudes
        ``|a| + |b|`` of their operands (for the hysteresis of the event indicators), all given the held
        values ``m`` of the relations they contain (an event iterates to a fixed point).
    """

    name: str
    states: list
    inputs: list
    parameters: list
    calculated: list
    algebraics: list
    rhs: ca.Function
    algebraics_fn: ca.Function
    calculated_fn: ca.Function
    checks: ca.Function
    asserts: list
    rhs_frozen: ca.Function = None
    algebraics_frozen: ca.Function = None
    events: ca.Function = None

    @property
    def n_events(self):
        """Number of event indicators (relations of states or inputs)."""
        return 0 if self.events is None else self.events.size1_out(0)


_RELATIONS = (ca.OP_LT, ca.OP_LE)


def freeze_relations(inputs, outputs, dynamic):
    """Replace every relation ``a < b`` or ``a <= b`` that depends on ``dynamic`` by a held value.

    The expressions are rebuilt operation by operation from the instructions of an SX function, so that a
    relation can be swapped for a symbol wherever CasADi's simplification put it. Relations between the same
    two operands share one held value (``b < a`` is its negation) and one zero-crossing function ``a - b``.

    Parameters
    ----------
    inputs : list of casadi.SX
        Column vectors the outputs are functions of (for instance ``[x, u, p]``).
    outputs : list of casadi.SX
        Column vectors to rebuild.
    dynamic : casadi.SX
        The symbols whose relations are held (states and inputs); relations of parameters alone stay.

    Returns
    -------
    frozen : list of casadi.SX
        ``outputs`` in terms of ``inputs`` and ``held``, dense.
    held : casadi.SX
        Symbols ``m[n_z]`` of the held relation values (1 true, 0 false).
    indicators : casadi.SX
        Zero-crossing functions ``z[n_z]``, one per held value.
    live : casadi.SX
        The relations' current values ``m[n_z]``; like ``indicators``, in terms of ``inputs`` and of the held
        values of the relations nested in their operands.
    scale : casadi.SX
        ``|a| + |b|`` for each relation, shape (n_z,).
    """
    outputs = [ca.densify(o) for o in outputs]
    fn = ca.Function("freeze", inputs, outputs)
    work = [None] * fn.sz_w()
    rebuilt = [[ca.SX(0)] * o.numel() for o in outputs]
    pairs, held, live = [], [], []
    for k in range(fn.n_instructions()):
        op, arg, res = fn.instruction_id(k), fn.instruction_input(k), fn.instruction_output(k)
        if op == ca.OP_INPUT:
            work[res[0]] = inputs[arg[0]][arg[1]]
        elif op == ca.OP_OUTPUT:
            rebuilt[res[0]][res[1]] = work[arg[0]]
        elif op == ca.OP_CONST:
            work[res[0]] = ca.SX(fn.instruction_constant(k))
        elif op in _RELATIONS and ca.depends_on(work[arg[0]] - work[arg[1]], dynamic):
            a, b = work[arg[0]], work[arg[1]]
            value = None
            for j, (aj, bj) in enumerate(pairs):
                if ca.is_equal(a, aj, 100) and ca.is_equal(b, bj, 100):
                    value = held[j]
                elif ca.is_equal(a, bj, 100) and ca.is_equal(b, aj, 100):
                    value = 1 - held[j]
            if value is None:
                pairs.append((a, b))
                held.append(ca.SX.sym(f"m{len(held)}"))
                live.append(ca.SX.binary(op, a, b))
                value = held[-1]
            work[res[0]] = value
        elif len(arg) == 1:
            work[res[0]] = ca.SX.unary(op, work[arg[0]])
        elif len(arg) == 2:
            work[res[0]] = ca.SX.binary(op, work[arg[0]], work[arg[1]])
        else:  # pragma: no cover - SX has no other operation shapes
            raise ModelStructureError(f"cannot rebuild CasADi operation {op} with {len(arg)} operands")
    frozen = [ca.vertcat(*r) for r in rebuilt]
    m = ca.vertcat(*held) if held else ca.SX.zeros(0)
    z = ca.vertcat(*[a - b for a, b in pairs]) if pairs else ca.SX.zeros(0)
    scale = ca.vertcat(*[ca.fabs(a) + ca.fabs(b) for a, b in pairs]) if pairs else ca.SX.zeros(0)
    return frozen, m, z, (ca.vertcat(*live) if live else ca.SX.zeros(0)), scale


def _to_sx(flat):
    """Re-express the MX equations in SX over fresh scalar symbols (SX allows cheap substitution)."""
    names = list(flat.symbols)
    mx_in = [flat.symbols[n] for n in names]
    der_names = [s.name for s in flat.states]
    mx_in += [flat.der_symbols[n] for n in der_names]
    sx = {n: ca.SX.sym(n) for n in names}
    sx_der = {n: ca.SX.sym(f"der({n})") for n in der_names}
    # parameters bound to expressions become unknowns with their own equation
    eqs_mx = list(flat.equations)
    for p in flat.parameters:
        if isinstance(p.value, ca.MX):
            eqs_mx.append(flat.symbols[p.name] - p.value)
    fn = ca.Function("dae", mx_in, [ca.vertcat(*eqs_mx)])
    try:
        fn = fn.expand()
    except RuntimeError as exc:  # pragma: no cover - depends on pymoca's output
        raise ModelStructureError(f"cannot expand the flat equations to SX: {exc}") from exc
    args = [sx[n] for n in names] + [sx_der[n] for n in der_names]
    residual = fn(*args)
    return sx, sx_der, [residual[i] for i in range(residual.shape[0])]


def _solve_blocks(equations, unknowns):
    """Solve ``equations`` (SX scalars, each = 0) for ``unknowns`` (SX symbols) by forward substitution."""
    eqs = list(equations)
    remaining = list(range(len(unknowns)))
    solution = {}
    if len(eqs) != len(unknowns):
        raise ModelStructureError(f"model is not balanced: {len(eqs)} equations for {len(unknowns)} unknowns")
    while remaining:
        progress = False
        for i, eq in enumerate(eqs):
            if eq is None:
                continue
            deps = [j for j in remaining if ca.depends_on(eq, unknowns[j])]
            if len(deps) == 0:
                raise ModelStructureError(
                    f"equation {i} reduces to {eq} = 0 and fixes no unknown: it is redundant or inconsistent "
                    "(pymoca resolves a modifier such as `c(x=x)` inside the component, giving x = x; "
                    "rename one side)"
                )
            if len(deps) != 1:
                continue
            j = deps[0]
            w = unknowns[j]
            slope = ca.jacobian(eq, w)
            if ca.depends_on(slope, w):
                continue  # nonlinear in w: try the others first
            value = ca.simplify(-ca.substitute(eq, w, ca.SX(0)) / slope)
            solution[j] = value
            remaining.remove(j)
            eqs[i] = None
            eqs = [None if e is None else ca.substitute(e, w, value) for e in eqs]
            progress = True
        if not progress:
            block = [e for e in eqs if e is not None]
            w = ca.vertcat(*[unknowns[j] for j in remaining])
            r = ca.vertcat(*block)
            jac = ca.jacobian(r, w)
            if ca.depends_on(jac, w):
                names = ", ".join(unknowns[j].name() for j in remaining)
                raise ModelStructureError(f"nonlinear algebraic loop in {names}; the FMU has no Newton solver")
            values = ca.solve(jac, -ca.substitute(r, w, ca.SX.zeros(w.shape)))
            for k, j in enumerate(list(remaining)):
                solution[j] = values[k]
            remaining = []
    # values may still refer to unknowns solved later; substitute until closed
    ordered = [unknowns[j] for j in range(len(unknowns))]
    vals = ca.vertcat(*[solution[j] for j in range(len(unknowns))])
    for _ in range(len(unknowns)):
        if not ca.depends_on(vals, ca.vertcat(*ordered)):
            break
        vals = ca.substitute(vals, ca.vertcat(*ordered), vals)
    return vals


def make_explicit(flat):
    """Turn a :class:`~tea_cosim.modelica.flatten.FlatModel` into an :class:`ExplicitModel`.

    Parameters
    ----------
    flat : tea_cosim.modelica.flatten.FlatModel
        The flattened model: its equations are solved for the state derivatives, the algebraic variables
        and the parameters bound to expressions.

    Returns
    -------
    ExplicitModel
        Lifted asserts (algebraics named with ``ASSERT_PREFIX``) are left out of ``algebraics`` and
        evaluated by ``checks``.

    Raises
    ------
    ModelStructureError
        If the model is unbalanced, has a nonlinear algebraic loop or uses derivatives of algebraic
        variables (index > 1).
    """
    sx, sx_der, eqs = _to_sx(flat)
    free = [p for p in flat.parameters if not isinstance(p.value, ca.MX)]
    calculated = [p for p in flat.parameters if isinstance(p.value, ca.MX)]
    unknown_vars = [sx_der[s.name] for s in flat.states] + [sx[a.name] for a in flat.algebraics]
    unknown_vars += [sx[p.name] for p in calculated]
    vals = _solve_blocks(eqs, unknown_vars)
    x = ca.vertcat(*[sx[s.name] for s in flat.states])
    u = ca.vertcat(*[sx[v.name] for v in flat.inputs])
    p = ca.vertcat(*[sx[v.name] for v in free])
    n_x, n_alg = len(flat.states), len(flat.algebraics)
    xdot = vals[:n_x]
    alg = vals[n_x:n_x + n_alg]
    calc = vals[n_x + n_alg:]
    leftover = ca.symvar(ca.vertcat(xdot, alg))
    allowed = {s.name() for s in ca.symvar(ca.vertcat(x, u, p))}
    stray = [s.name() for s in leftover if s.name() not in allowed]
    if stray:
        raise ModelStructureError(f"explicit form still depends on {stray}")
    assert_idx = [i for i, a in enumerate(flat.algebraics) if a.name.startswith(ASSERT_PREFIX)]
    checks_expr = ca.vertcat(*[alg[i] for i in assert_idx]) if assert_idx else ca.SX.zeros(0)
    if ca.depends_on(checks_expr, ca.vertcat(x, u)):
        raise ModelStructureError("an assert depends on states or inputs; only parameter asserts are supported")
    visible = [i for i, a in enumerate(flat.algebraics) if not a.name.startswith(ASSERT_PREFIX)]
    alg_visible = ca.vertcat(*[alg[i] for i in visible])
    opts = {"cse": True}
    rhs = ca.Function("rhs", [x, u, p], [xdot], ["x", "u", "p"], ["xdot"], opts)
    algebraics_fn = ca.Function("algebraics", [x, u, p], [alg_visible], ["x", "u", "p"], ["alg"], opts)
    calculated_fn = ca.Function("calculated", [p], [calc], ["p"], ["calc"], opts)
    checks = ca.Function("checks", [p], [checks_expr], ["p"], ["ok"], opts)
    (xdot_f, alg_f), m, z, live, scale = freeze_relations([x, u, p], [xdot, alg_visible], ca.vertcat(x, u))
    rhs_frozen = ca.Function("rhs_frozen", [x, u, p, m], [xdot_f], ["x", "u", "p", "m"], ["xdot"], opts)
    algebraics_frozen = ca.Function("algebraics_frozen", [x, u, p, m], [alg_f], ["x", "u", "p", "m"], ["alg"], opts)
    events = ca.Function("events", [x, u, p, m], [z, live, scale], ["x", "u", "p", "m"], ["z", "m_now", "scale"],
                         opts)
    return ExplicitModel(
        name=flat.name,
        states=list(flat.states),
        inputs=list(flat.inputs),
        parameters=free,
        calculated=calculated,
        algebraics=[flat.algebraics[i] for i in visible],
        rhs=rhs,
        algebraics_fn=algebraics_fn,
        calculated_fn=calculated_fn,
        checks=checks,
        asserts=list(flat.asserts),
        rhs_frozen=rhs_frozen,
        algebraics_frozen=algebraics_frozen,
        events=events,
    )
