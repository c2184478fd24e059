"""bomhe: data-driven moving horizon estimation learned by Bayesian optimisation.

A thin layer over the C++ extension ``bomhe._bomhe``: argument normalisation, tqdm progress and
docstrings. Every computation is the C++ library's (the same code the ``bomhe`` command runs).
Arrays are (samples x channels), float64; bad input raises ValueError with the CLI's message.
See docs/python.md.
"""

import json as _json
import os as _os

import numpy as _np

from . import _bomhe
from . import sym  # noqa: F401  (bomhe.sym: symbolic models)
from ._bomhe import (  # noqa: F401  (re-exported)
    EstimateResult,
    FilterSummary,
    IdentifyResult,
    LearnResult,
    GreyBoxLearnResult,
    LinearModel,
    MheSummary,
    Model,
    ModelBase,
    MovingHorizonEstimator as _MovingHorizonEstimator,
    Record,
    SymbolicModel,
    ValidationResult,
    WindowStats,
    read_model,
    read_record,
    reference_system,
    reference_system_names,
    solver_option_names,
    write_record,
)

__version__ = _bomhe.__version__

__all__ = [
    "LinearModel", "Model", "SymbolicModel", "sym", "Record", "MovingHorizonEstimator", "EstimateResult",
    "LearnResult", "GreyBoxLearnResult", "IdentifyResult", "ValidationResult", "MheSummary", "FilterSummary",
    "simulate", "estimate", "learn", "identify", "validate", "fleet", "read_model", "write_model", "read_record", "write_record",
    "reference_system", "reference_system_names", "solver_option_names", "__version__",
]


def _bounds_kwargs(bounds):
    """bounds: None, (x_lo, x_hi) for the states, or a dict with x_lo, x_hi, w_lo, w_hi."""
    if bounds is None:
        return {}
    if isinstance(bounds, dict):
        unknown = set(bounds) - {"x_lo", "x_hi", "w_lo", "w_hi"}
        if unknown:
            raise ValueError("bounds: unknown key(s) %s (expected x_lo, x_hi, w_lo, w_hi)" % sorted(unknown))
        return dict(bounds)
    try:
        lo, hi = bounds
    except (TypeError, ValueError):
        raise ValueError("bounds: expected (x_lo, x_hi) or a dict with x_lo, x_hi, w_lo, w_hi") from None
    return {"x_lo": lo, "x_hi": hi}


def _from_mat(path, columns="", Ts=None):
    """A record from a MATLAB file (v5 or v7.3), e.g. ``Record.from_mat("d.mat", "u=uEst,y=yEst")``.

    ``columns`` names the variables as the CLI's ``--columns`` does (role=variable, roles t, u, y,
    x; u, y, x may repeat); a dict ``{"u": "uEst", "y": ["y1", "y2"]}`` is accepted too. Without
    it, the variables named t, u, y, x are read. Without a t variable the time is 0, 1, 2, ...;
    ``Ts`` (the sample time, as iddata's) makes it 0, Ts, 2 Ts, ... (not allowed with a t variable).
    """
    if isinstance(columns, dict):
        parts = []
        for role, names in columns.items():
            for name in [names] if isinstance(names, str) else names:
                parts.append("%s=%s" % (role, name))
        columns = ",".join(parts)
    if not str(path).endswith(".mat"):
        raise ValueError("%s: not a .mat file" % path)
    if Ts is not None:
        try:
            Ts = float(Ts)
        except (TypeError, ValueError):
            raise ValueError("Ts: expected a positive number, got %r" % (Ts,)) from None
        if not (Ts > 0 and Ts < float("inf")):
            raise ValueError("Ts: expected a positive finite number, got %r" % Ts)
    rec = read_record(str(path), columns)
    if Ts is None:
        return rec
    if rec.samples > 1 and not _np.array_equal(rec.t, _np.arange(rec.samples, dtype=float)):
        raise ValueError("Ts: the file's t variable gives the time already")
    return Record(_np.arange(rec.samples) * Ts, rec.u if rec.nu else None, rec.y, rec.x)


Record.from_mat = staticmethod(_from_mat)
Record.from_csv = staticmethod(lambda path: read_record(path))


def simulate(system, seed=1, steps=None, u=None, x0=None, Q=None, R=None, dt=None):
    """Seeded simulation (the CLI's ``bomhe simulate``).

    ``system`` is a reference system's name ("leak", "heat", "reactor"; its own noise, inputs and
    initial state), a model (LinearModel, SymbolicModel or Model) or a model file's path, simulated
    with inputs ``u`` (samples x nu), or ``steps`` when it has no input, from ``x0`` (None: a model
    file's x0, zeros for a LinearModel; a nonlinear Model needs it) with process noise covariance
    ``Q`` and measurement noise covariance ``R`` (zero when None). ``dt``: the record's time step
    (default: a symbolic model's sample time, else 1). ``seed`` is an integer in 0..2**64-1.
    Returns a Record with the true state x.
    """
    if dt is None:
        dt = getattr(system, "sample_time", None) or 1.0
    if isinstance(system, str) and (system in reference_system_names() or not _os.path.exists(system)):
        if u is not None or x0 is not None or Q is not None or R is not None:
            raise ValueError("simulate: a reference system uses its own u, x0, Q and R")
        return _bomhe.simulate_system(system, seed, steps)
    return _bomhe.simulate_model(system, u=u, steps=steps, x0=x0, Q=Q, R=R, seed=seed, dt=dt)


def estimate(record, model, method="mhe", horizon=None, Q=None, R=None, P0=None, x0=None, bounds=None,
             arrival="filtering", solver="automatic", smooth=False, solver_options=None):
    """State estimates over a record: MHE (``method="mhe"``), Kalman filter ("kf") or EKF ("ekf").

    ``model`` is a LinearModel, a Model, or a model file's path: then every setting left None is the
    file's, exactly as ``bomhe estimate --model <file>`` (the same defaults, the same numbers).
    Q, R, P0 are covariances (a number, a diagonal or a matrix; SPD). ``x0``: None (the default)
    estimates x0 for this record, as ``bomhe estimate`` does (linear models; a nonlinear model
    needs x0); "model" takes a model file's; or the vector. ``P0``: None is a model file's (needed
    with a model object), "diffuse" (the exact diffuse prior for "kf"/"ekf", its large-kappa form
    for "mhe", as the CLI's ``--P0 diffuse``), or a covariance. ``horizon``: None is a model
    file's, else 10. ``bounds``: (x_lo, x_hi) on the states or a dict with x_lo, x_hi, w_lo, w_hi
    (MHE only). ``solver_options``: a dict of window solver options by their C++ names (MHE only;
    e.g. {"sqp.max_iterations": 200, "sqp.exact_hessian_after": 0, "sqp.real_time_iterations": 2,
    "ipopt.tol": 1e-8}; ``bomhe estimate --solver-option``; an unknown name lists the valid ones),
    over a model file's "solver_options". ``smooth``: also the fixed-interval smoother x_{t|T} (``bomhe estimate --smooth``:
    the full-information batch for "mhe", linear models without bounds; RTS for "kf"/"ekf").
    Returns an EstimateResult: x_hat, y_hat (h(x_{t|t})), y_pred (the one-step prediction
    h(x_{t|t-1}), the CLI's ypred), x_variance (samples x channels), x_smooth and y_smooth (None
    without ``smooth``), window_cost, total_cost, neg_log_likelihood (without the 2 pi constant),
    log_likelihood (the full Gaussian value, as ``validate``'s), windows (per-window statistics)
    and summary (MheSummary, or a FilterSummary for "kf" and "ekf").
    """
    return _bomhe.estimate(record, model, method=method, horizon=horizon, Q=Q, R=R, P0=P0, x0=x0,
                           arrival=arrival, solver=solver, smooth=smooth, solver_options=solver_options,
                           **_bounds_kwargs(bounds))


class MovingHorizonEstimator(_MovingHorizonEstimator):
    """Online MHE: ``step(y, u=None)`` takes one sample and returns the estimate x_hat_{t|t}.

    ``model``: a LinearModel, a Model or a model file's path (its settings are the defaults).
    ``x0`` None: a model file's x0, zeros for a LinearModel (online there is no record to estimate
    it from); a nonlinear Model needs x0. One estimator may be used from several threads: its calls
    take turns (a call from inside its own model callback raises ValueError). ``solver_options``: as
    for ``estimate``.
    """

    def __init__(self, model, horizon=None, Q=None, R=None, P0=None, x0=None, bounds=None,
                 arrival="filtering", solver="automatic", solver_options=None):
        super().__init__(model, horizon=horizon, Q=Q, R=R, P0=P0, x0=x0, arrival=arrival, solver=solver,
                         solver_options=solver_options, **_bounds_kwargs(bounds))


def write_model(path, model, Q, R, P0, x0=None, horizon=10, bounds=None):
    """A model file in the CLI's JSON (``bomhe estimate --model`` reads it), by the CLI's output rule.

    ``model``: a LinearModel (a linear model file) or a SymbolicModel (a symbolic model file, its
    expressions printed from the graph: reading it back gives the same tapes).
    ``bomhe.write_model(path, **bomhe.read_model(other))`` copies a model file.
    """
    _bomhe.write_model(path, model, Q, R, P0, x0=x0, horizon=horizon, **_bounds_kwargs(bounds))


def _model_dict(m):
    d = {"A": m.A.tolist(), "C": m.C.tolist()}
    if m.nu > 0:
        d["B"] = m.B.tolist()
    if any(m.c):
        d["c"] = m.c.tolist()
    return d


def _spec_text(spec):
    if isinstance(spec, str):
        return spec
    if isinstance(spec, _os.PathLike):
        return _os.fspath(spec)
    if not isinstance(spec, dict):
        raise ValueError("spec: expected a dict (the JSON learn specification) or its JSON text")
    spec = dict(spec)
    if isinstance(spec.get("base"), LinearModel):
        spec["base"] = _model_dict(spec["base"])
    if isinstance(spec.get("model"), _bomhe.SymbolicModel):  # a grey-box spec's model, inline
        spec["model"] = _json.loads(_bomhe._symbolic_model_text(spec["model"]))

    def plain(v):
        if hasattr(v, "tolist"):
            return v.tolist()
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        return v

    try:
        return _json.dumps(plain(spec), allow_nan=False)
    except (TypeError, ValueError) as e:
        raise ValueError("spec: not representable as JSON: %s" % e) from None


class _TqdmProgress:
    def __init__(self, budget):
        import tqdm  # noqa: F401

        self._bar = tqdm.tqdm(total=budget, unit="eval", desc="BOMHE")

    def __call__(self, e):
        if e["refinement"]:
            self._bar.set_description("refining")
        else:
            self._bar.update(1)
        self._bar.set_postfix(best=e["best"], refresh=False)

    def close(self):
        self._bar.close()


def learn(record, spec, progress=None, checkpoint=None, resume=False, threads=None, budget=None, seed=None,
          batch=None):
    """BOMHE (the paper's Algorithm 1): learn the free entries of a linear model from a record, or
    (grey box) the named constants of a nonlinear model.

    ``spec`` is a dict in the JSON schema of ``bomhe learn --spec`` (its "base" may be a
    LinearModel), or its JSON text. A grey-box spec names a built-in "system" or a symbolic
    "model" (a file's path, its dict, or a SymbolicModel) with {"free": {"name": [lo, hi], ..}}; it
    returns a GreyBoxLearnResult (constants, std_dev, correlation, warnings for the constants the
    record determines poorly, also issued as UserWarning; save() writes the file `bomhe estimate
    --model` reads). ``progress``: None shows a tqdm bar when tqdm is installed,
    False shows nothing, a callable is called after every evaluation with a dict (iteration,
    budget, theta, value, finite, best, refinement, seconds). ``checkpoint`` (a path) appends every
    evaluation; ``resume=True`` continues from it. Ctrl-C (KeyboardInterrupt) stops the run at the
    next evaluation and leaves the checkpoint resumable; an exception raised by the callback stops
    it the same way and propagates. batch (1..1024), threads (1..64), budget (1..100000), seed
    (0..2**64-1) override the spec's, as the CLI's options do, with their ranges and messages: batch
    (proposals per BO iteration) and the seed fix the result; threads only says how many evaluations
    run at once, so any threads gives the same result. The checkpoint may not be the spec, its base
    model or the file the record was read from (the CLI's output rule).
    """
    text = _spec_text(spec)
    path = ""
    if not text.lstrip().startswith("{"):  # a spec file, read as `bomhe learn --spec` reads it
        path, text = text, ""
    bar = None
    callback = None
    if progress is None:
        try:
            parsed = _json.loads(text) if text else {}
            default = 40 if ("system" in parsed or "model" in parsed) else 200  # the learners' defaults
            total = budget if isinstance(budget, int) and not isinstance(budget, bool) and budget > 0 else (
                parsed.get("budget", default))
            bar = _TqdmProgress(total)
            callback = bar
        except (ImportError, ValueError, AttributeError):
            callback = None
    elif progress is not False:
        if not callable(progress):
            raise ValueError("progress: expected None, False or a callable")
        callback = progress
    try:
        return _bomhe.learn(record, text, path, progress=callback,
                            checkpoint="" if checkpoint is None else _os.fspath(checkpoint),
                            resume=resume, batch=batch, threads=threads, budget=budget, seed=seed)
    finally:
        if bar is not None:
            bar.close()


def identify(record, order="auto", method="combined", block_rows=None, detrend=True):
    """Subspace identification (SLICOT MOESP / N4SID) of a linear model: ``bomhe identify``.

    ``order``: "auto" (the smallest stable order within 5 % of the best free-run simulation error on
    the held-out last third of the record) or n; ``method``: "combined" (MOESP for A, C; N4SID for B),
    "moesp" or "n4sid"; ``block_rows``: s (None: automatic); ``detrend``: remove the means of u and y
    and give the model the offset c (as the CLI without --no-detrend). Missing outputs (NaN) are
    accepted (docs/identification.md).
    Returns an IdentifyResult: A, B, C, K, S, D (SLICOT's feedthrough estimate, not in the model),
    singular_values, order, block_rows, order_score and held_out_from (the automatic order's
    scores), warnings, and the model file's c, Q, R (made definite), P0, x0 and ``.model`` (a
    LinearModel); ``save(path)`` writes the model file ``bomhe identify -o`` writes.
    """
    if hasattr(order, "__index__") and not isinstance(order, (str, bool)):
        order = int(order.__index__())
    if block_rows is not None and hasattr(block_rows, "__index__") and not isinstance(block_rows, bool):
        block_rows = int(block_rows.__index__())
    return _bomhe.identify(record, order=order, method=method, block_rows=block_rows, detrend=detrend)


def validate(record, model, Q=None, R=None, x0=None, P0=None, lags=25):
    """Validation of a model on a record (``bomhe validate``): fit %, RMS, whiteness, likelihood.

    ``model``: a LinearModel or SymbolicModel (then Q and R are needed), a model file's path (its Q,
    R and P0 are the defaults, as the CLI's), an IdentifyResult (its Q, R, P0) or a ``read_model`` dict.
    ``x0``: None / "estimate" (estimated for the record; a symbolic model's is not estimated: a model
    file's x0, else give one), "model" (a model file's) or a vector, used for both the free run and
    the predictor (the EKF's for a nonlinear model). ``P0``: None (the model file's; diffuse for a bare
    LinearModel), "diffuse", or a covariance. ``lags``: of the whiteness and cross-correlation tests.
    Returns a ValidationResult (per-output arrays; cross_correlation is (ny, nu, lags + 1)), with the
    log-likelihood (full Gaussian; exact diffuse with the diffuse prior), parameters, observations,
    aic and bic.
    """
    if isinstance(model, _os.PathLike):
        model = _os.fspath(model)
    if isinstance(model, IdentifyResult):
        Q = model.Q if Q is None else Q
        R = model.R if R is None else R
        P0 = model.P0 if P0 is None else P0
        if isinstance(x0, str) and x0 == "model":
            x0 = model.x0
        model = model.model
    elif isinstance(model, dict):
        d = model
        if "model" not in d:
            raise ValueError("model: a dict needs the key \"model\" (as read_model returns)")
        Q = d.get("Q") if Q is None else Q
        R = d.get("R") if R is None else R
        if P0 is None and d.get("P0") is not None:
            P0 = d["P0"]
        nonlinear_default = not d["model"].is_linear and (x0 is None or (isinstance(x0, str) and x0 == "estimate"))
        if nonlinear_default or (isinstance(x0, str) and x0 == "model"):
            x0 = d.get("x0") if d.get("x0") is not None and d["x0"].size else None
            if x0 is None:
                x0 = [0.0] * d["model"].nx
        model = d["model"]
    if isinstance(lags, bool) or not hasattr(lags, "__index__"):
        raise ValueError("lags: expected an integer, got %s" % type(lags).__name__)
    return _bomhe.validate(record, model, Q=Q, R=R, x0=x0, P0=P0, lags=int(lags.__index__()))


def fleet(manifest, out, threads=0, batch=0, budget=0, seed=None, shard=None, quiet=False, merge=False):
    """One learn + validate per manifest row (``bomhe fleet``, docs/scale-out.md), in this process.

    ``manifest``: a CSV ``name,record,spec[,columns][,validation]`` (paths relative to its folder);
    ``out``: the folder that receives ``<name>.json``, ``<name>.validation.json`` and
    ``summary.csv``/``summary.json`` -- the very files the command writes. Rows complete from an
    earlier run (same inputs, by content hash) are skipped; a bad row fails alone. ``threads``,
    ``batch``, ``budget``, ``seed`` override every row's spec (0 / None: the spec's); ``shard``:
    ``(i, K)``, 1-based, runs rows r with r mod K = i - 1 (no summary); ``merge=True`` only writes
    the summary of ``out`` (``manifest`` is then ignored). Progress lines go to stderr unless
    ``quiet``. Returns a dict: ``rows`` (summary.json's entries), ``ok``, ``failed``, ``missing``,
    ``skipped``.
    """
    i, k = (1, 1) if shard is None else shard
    return _bomhe.fleet(_os.fspath(manifest), _os.fspath(out), threads=threads, batch=batch, budget=budget,
                        seed=seed, shard=i - 1, shards=k, quiet=quiet, merge=merge)
