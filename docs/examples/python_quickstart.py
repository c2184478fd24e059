"""bomhe from Python: simulate -> learn -> estimate -> a figure (docs/python.md).

    PYTHONPATH=build/release/python /usr/bin/python3 docs/examples/python_quickstart.py [out.png]
"""
import sys

import matplotlib

matplotlib.use("Agg")  # files only, no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import bomhe  # noqa: E402

# 1. A seeded record of the paper's leak-detection system (5 tanks, T = 90), with its true state.
leak = bomhe.reference_system("leak")
record = bomhe.simulate("leak", seed=1)
print(record, "version", bomhe.__version__)

# 2. Learn the 9 non-zero entries of A by Bayesian optimisation (a short budget for the example; most
#    of the box [0, 5] gives an unstable A, so most of the 40 proposals are infeasible).
spec = {
    "base": leak["model"],                 # the structure (and C = I) comes from the base model
    "free": "nonzeros_of_A", "bounds": [0, 5],
    "Q": leak["Q"], "R": leak["R"], "P0": leak["P0"], "horizon": leak["horizon"],
    "budget": 40, "refine_evaluations": 100, "seed": 1,
}
learned = bomhe.learn(record, spec, progress=False)
print(learned.brief_report())

# 3. Estimate with the learned model and with the true one (the same MHE settings; no state bounds:
#    this simulated system's states take both signs).
common = dict(Q=leak["Q"], R=leak["R"], P0=leak["P0"], horizon=leak["horizon"])
est = bomhe.estimate(record, learned.model, **common)
true = bomhe.estimate(record, leak["model"], **common)
for name, e in [("learned", est), ("true model", true)]:
    mae = np.mean(np.abs(record.x[1:, [2, 4]] - e.x_hat[1:, [2, 4]]))
    print("MAE on x3, x5 (%s): %.3f   %s" % (name, mae, e.summary.brief_report()))

# 4. A figure: truth, measurement and both estimates of the leak state x5.
fig, ax = plt.subplots(figsize=(7, 3.5))
ax.plot(record.t, record.x[:, 4], "k-", label="truth x5")
ax.plot(record.t, record.y[:, 4], ".", color="0.6", label="measurement y5")
ax.plot(record.t, true.x_hat[:, 4], "--", label="MHE, true model")
ax.plot(record.t, est.x_hat[:, 4], "-", label="MHE, learned model")
ax.fill_between(record.t, est.x_hat[:, 4] - 2 * np.sqrt(est.x_variance[:, 4]),
                est.x_hat[:, 4] + 2 * np.sqrt(est.x_variance[:, 4]), alpha=0.2, label="±2σ (Riccati)")
ax.set_xlabel("k")
ax.legend(fontsize=8)
fig.tight_layout()
out = sys.argv[1] if len(sys.argv) > 1 else "python_quickstart.png"
fig.savefig(out, dpi=100)
print("figure ->", out)
