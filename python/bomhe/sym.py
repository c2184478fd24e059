"""Symbolic models from Python: ``bomhe.sym`` (docs/python.md, "Symbolic models").

Write the model once with symbols, operators (+ - * / ** and unary minus) and this module's functions
(sqrt exp log sin cos tan tanh abs min max pow, the names of the model file's expressions). The
functions are traced once into the C++ expression graph, the one the symbolic model file is parsed
into, so ``bomhe.sym.model(...)`` equals the same model read from its file bit for bit; from then on
the model is evaluated in C++ with exact first and second derivatives and no Python call.

    from bomhe import sym
    reactor = sym.model(
        states=["cA", "cB", "cC"], outputs=["P"],
        parameters={"k1": 0.5, "km1": 0.05, "k2": 0.2, "km2": 0.01, "RT": 32.84},
        ode=lambda x, u, p: ...,        # dx/dt, a list of expressions (one per state)
        output=lambda x, p: [p.RT * (x[0] + x[1] + x[2])],
        sample_time=0.25, integrator={"method": "rk4", "steps": 2})

Expressions have no truth value (``if x > 0`` and Python's own ``min``/``max`` raise TypeError):
write ``sym.max(x, 0)``. NumPy's ``np.sqrt(e)``, ``np.exp(e)``... on an expression work too.
"""

from . import _bomhe
from ._bomhe import Expr, SymbolicModel  # noqa: F401  (re-exported)

__all__ = ["Expr", "SymbolicModel", "symbol", "symbols", "model",
           "sqrt", "exp", "log", "sin", "cos", "tan", "tanh", "abs", "min", "max", "pow"]


def symbol(name):
    """The variable ``name`` (a state, input or parameter of the model it is used in)."""
    return _bomhe._sym_symbol(str(name))


def symbols(names):
    """Symbols from ``"a b c"`` (or ``"a, b, c"``, or a list of names): a tuple, or one symbol for one name."""
    if isinstance(names, str):
        names = names.replace(",", " ").split()
    out = tuple(symbol(n) for n in names)
    return out[0] if len(out) == 1 else out


def _function(name):
    def f(*args):
        return _bomhe._sym_function(name, *args)

    f.__name__ = name
    f.__doc__ = "%s of bomhe.sym expressions (or numbers), as in the model file's expressions." % name
    return f


sqrt = _function("sqrt")
exp = _function("exp")
log = _function("log")
sin = _function("sin")
cos = _function("cos")
tan = _function("tan")
tanh = _function("tanh")
abs = _function("abs")  # noqa: A001 (shadows the builtin inside bomhe.sym only)
min = _function("min")  # noqa: A001
max = _function("max")  # noqa: A001
pow = _function("pow")  # noqa: A001


class _Parameters(dict):
    """The parameter symbols, by name: ``p["k1"]`` or ``p.k1``."""

    def __getattr__(self, name):
        try:
            return self[name]
        except KeyError:
            raise AttributeError("no parameter named %r (parameters: %s)" % (name, ", ".join(self) or "none")) from None


def _names(value, field):
    if value is None:
        return []
    if isinstance(value, str):
        value = value.replace(",", " ").split()
    names = []
    for i, v in enumerate(value):
        if isinstance(v, Expr):
            v = str(v)
        if not isinstance(v, str):
            raise ValueError("%s[%d]: expected a name (a string or a symbol), got %s" % (field, i, type(v).__name__))
        names.append(v)
    return names


def _expressions(value, args, field):
    if callable(value):
        value = value(*args)
    if isinstance(value, (Expr, int, float)):
        value = [value]
    try:
        return list(value)
    except TypeError:
        raise ValueError("%s: expected a list of expressions (or a function returning one), got %s"
                         % (field, type(value).__name__)) from None


def model(states, outputs, output, ode=None, step=None, inputs=(), parameters=None, definitions=None,
          sample_time=None, integrator=None):
    """A SymbolicModel: the model file's content, with expressions traced from Python.

    ``states``, ``inputs``, ``outputs``: names (a list, or one string "a b c"; symbols are accepted).
    ``parameters``: {name: value}, in order. ``ode`` (continuous time: dx/dt, with ``sample_time`` and
    ``integrator`` {"method": "rk4", "steps": k}, or just k; default 1 step) or ``step`` (discrete time:
    x at the next sample): one expression per state, or a function ``f(x, u, p)`` returning them, called
    once with the state and input symbols (lists) and the parameters (``p.name`` or ``p["name"]``).
    ``output``: one expression per output, or ``h(x, p)``. ``definitions``: {name: expression} that
    name subexpressions when the model is written to a file (optional).
    """
    if (ode is None) == (step is None):
        raise ValueError("model: give ode (continuous time) or step (discrete time), exactly one of them")
    states = _names(states, "states")
    inputs = _names(inputs, "inputs")
    outputs = _names(outputs, "outputs")
    # Names may be given as symbols too (str(symbol) is its name).
    params = [] if parameters is None else [(str(k), float(v)) for k, v in dict(parameters).items()]
    x = [symbol(n) for n in states]
    u = [symbol(n) for n in inputs]
    p = _Parameters((n, symbol(n)) for n, _ in params)
    continuous = ode is not None
    dynamics = _expressions(ode if continuous else step, (x, u, p), "ode" if continuous else "step")
    out = _expressions(output, (x, p), "output")
    steps = 1
    if integrator is not None:
        if not continuous:
            raise ValueError("integrator: only for a continuous-time model (ode)")
        if isinstance(integrator, dict):
            unknown = set(integrator) - {"method", "steps"}
            if unknown:
                raise ValueError("integrator: unknown key(s) %s (expected method, steps)" % sorted(unknown))
            if integrator.get("method", "rk4") != "rk4":
                raise ValueError('integrator.method: expected "rk4", got %r' % integrator["method"])
            steps = integrator.get("steps", 1)
        else:
            steps = integrator
        if isinstance(steps, bool) or not hasattr(steps, "__index__"):
            raise ValueError("integrator.steps: expected an integer, got %r" % (steps,))
        steps = int(steps.__index__())
    defs = [] if definitions is None else [(str(k), v) for k, v in dict(definitions).items()]
    return SymbolicModel(states=states, inputs=inputs, outputs=outputs, parameters=params, definitions=defs,
                         continuous=continuous, dynamics=dynamics, output=out,
                         sample_time=None if sample_time is None else float(sample_time),
                         integrator_steps=steps)
