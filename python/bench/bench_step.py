"""Cost of MovingHorizonEstimator.step() called from Python against the same steps run in C++.

    PYTHONPATH=build/release/python /usr/bin/python3 python/bench/bench_step.py [--repeat 7]
    PYTHONPATH=build/release/python /usr/bin/python3 python/bench/bench_step.py \
        --model docs/examples/reactor.json --system reactor

Default: the leak system (SPEC §6, N = 10, CHOLMOD path), one record of 91 samples, one estimator
object. With --model, a model file (e.g. the symbolic reactor, docs/examples/reactor.json: SQP path)
with its own settings, on the record of the reference system --system, or else one simulated from the
file's x0 with its Q and R, of --steps samples. "C++" is
MovingHorizonEstimator.run(record): the C++ run() resets and calls step() per sample in a C++ loop
(one Python call per record; its result conversion, y_hat = h(x_hat) included, is charged to C++).
"Python" calls step(y) once per sample from a Python loop after reset(). The best of --repeat timings
of --number records each is reported.
"""
import argparse
import time
import timeit

import numpy as np

import bomhe


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--number", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--model", help="a model file (linear or symbolic) instead of the leak system")
    ap.add_argument("--system", help="with --model: the reference system whose record is estimated")
    ap.add_argument("--steps", type=int, default=120, help="with --model: record length T")
    ap.add_argument("--wall", action="store_true", help="wall-clock instead of process CPU time")
    args = ap.parse_args()

    if args.model:
        d = bomhe.read_model(args.model)
        model = d["model"]
        name = args.model
        if args.system:
            rec = bomhe.simulate(args.system, seed=args.seed, steps=args.steps)
        else:
            u = None if model.nu == 0 else np.sin(0.1 * np.arange(args.steps + 1))[:, None].repeat(model.nu, 1)
            rec = bomhe.simulate(model, seed=args.seed, steps=args.steps, u=u, x0=d["x0"], Q=d["Q"], R=d["R"])
        kw = dict(horizon=d["horizon"], Q=d["Q"], R=d["R"], P0=d["P0"], x0=d["x0"], bounds=d["bounds"])
    else:
        s = bomhe.reference_system("leak")
        rec = bomhe.simulate("leak", seed=args.seed)
        model = s["model"]
        name = "leak"
        kw = dict(horizon=s["horizon"], Q=s["Q"], R=s["R"], P0=s["P0"], x0=s["x0"])
    ys = [row.copy() for row in rec.y]
    us = [row.copy() for row in rec.u] if rec.nu else [None] * len(ys)
    n = len(ys)
    mhe = bomhe.MovingHorizonEstimator(model, **kw)

    def python_loop():
        mhe.reset()
        for y, u in zip(ys, us):
            mhe.step(y, u)

    def cpp_loop():
        mhe.run(rec)  # MovingHorizonEstimator::run: reset, then step() per sample in C++

    # CPU time of this process (the machine may be shared); --wall for wall-clock time.
    clock = time.perf_counter if args.wall else time.process_time
    python_loop()
    cpp_loop()
    t_py = min(timeit.repeat(python_loop, timer=clock, repeat=args.repeat, number=args.number)) / args.number / n
    t_cpp = min(timeit.repeat(cpp_loop, timer=clock, repeat=args.repeat, number=args.number)) / args.number / n
    print("%s, N = %d, %d samples per record, best of %d x %d records, %s time"
          % (name, kw["horizon"], n, args.repeat, args.number, "wall-clock" if args.wall else "CPU"))
    print("step() from C++    (mhe.run)       : %8.2f us per step" % (t_cpp * 1e6))
    print("step() from Python (loop of step)  : %8.2f us per step" % (t_py * 1e6))
    print("ratio Python / C++                 : %8.2f" % (t_py / t_cpp))


if __name__ == "__main__":
    main()
