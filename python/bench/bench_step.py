"""Cost of MovingHorizonEstimator.step() called from Python against the same steps run in C++.

    PYTHONPATH=build/release/python /usr/bin/python3 python/bench/bench_step.py [--repeat 7]

The leak system (SPEC §6, N = 10, CHOLMOD path), one record of 91 samples. "C++" is
bomhe.estimate(), whose MovingHorizonEstimator::run() calls step() in a C++ loop (one Python call
for the whole record); "Python" calls step(y) once per sample from a Python loop. Both reset the
estimator per record. The best of --repeat timings of --number records each is reported.
"""
import argparse
import timeit

import bomhe


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--number", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()

    s = bomhe.reference_system("leak")
    rec = bomhe.simulate("leak", seed=args.seed)
    kw = dict(horizon=s["horizon"], Q=s["Q"], R=s["R"], P0=s["P0"], x0=s["x0"])
    ys = [row.copy() for row in rec.y]
    n = len(ys)
    mhe = bomhe.MovingHorizonEstimator(s["model"], **kw)

    def python_loop():
        mhe.reset()
        for y in ys:
            mhe.step(y)

    def cpp_loop():
        bomhe.estimate(rec, s["model"], **kw)

    python_loop()
    cpp_loop()
    t_py = min(timeit.repeat(python_loop, repeat=args.repeat, number=args.number)) / args.number / n
    t_cpp = min(timeit.repeat(cpp_loop, repeat=args.repeat, number=args.number)) / args.number / n
    print("leak, N = %d, %d samples per record, best of %d x %d records" % (s["horizon"], n, args.repeat, args.number))
    print("step() from C++    (bomhe.estimate): %8.2f us per step" % (t_cpp * 1e6))
    print("step() from Python (loop of step)  : %8.2f us per step" % (t_py * 1e6))
    print("ratio Python / C++                 : %8.2f" % (t_py / t_cpp))


if __name__ == "__main__":
    main()
