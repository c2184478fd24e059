#!/usr/bin/python3
# Free-run simulation RMS, fit % and one-step (Kalman predictor) RMS of a learned linear SISO model
# on t,u1,y1 records; x0 by least squares on the first 100 samples. Usage:
#   /usr/bin/python3 scripts/evaluate_linear_model.py result.json est.csv [val.csv ...]
import json, sys, numpy as np
res = json.load(open(sys.argv[1]))
m = res["model"]
def mat(v, r=None):
    a = np.array(v, dtype=float)
    return a
A = np.atleast_2d(mat(m["A"])); B = np.atleast_2d(mat(m["B"])); C = np.atleast_2d(mat(m["C"]))
c = np.array(m.get("c", [0]*A.shape[0]), dtype=float)
Q = np.atleast_2d(mat(m["Q"])); R = np.atleast_2d(mat(m["R"]))
if Q.shape != A.shape: Q = np.diag(np.ravel(Q)) if Q.size == A.shape[0] else Q*np.eye(A.shape[0])
if R.shape != (C.shape[0],)*2: R = np.diag(np.ravel(R))
print("rho(A) =", max(abs(np.linalg.eigvals(A))), "Q diag", np.diag(Q), "R", np.diag(R))
def load(f):
    d = np.genfromtxt(f, delimiter=",", names=True); return d["u1"], d["y1"]
for name in sys.argv[2:]:
    u, y = load(name); T = len(y); nx = A.shape[0]
    # free response: x_k = A^k x0 + forced(k); x0 by least squares on all samples (docs/conventions.md, "Identification and validation": estimated for the record)
    forced = np.zeros((T, nx)); x = np.zeros(nx); Phi = np.zeros((T, nx)); Ak = np.eye(nx)
    for k in range(T):
        forced[k] = x; Phi[k] = (C @ Ak).ravel(); x = A @ x + B.ravel()*u[k] + c; Ak = A @ Ak
    yf = forced @ C.ravel()
    x0 = np.linalg.lstsq(Phi[:100], (y - yf)[:100], rcond=None)[0]
    ysim = yf + Phi @ x0
    sim_rms = np.sqrt(np.mean((y - ysim)**2))
    fit = 100*(1 - np.linalg.norm(y - ysim)/np.linalg.norm(y - y.mean()))
    # one-step Kalman predictor from x0, P0 = I
    xp = x0.copy(); P = np.eye(nx); e = []
    for k in range(T):
        S = C @ P @ C.T + R; K = P @ C.T @ np.linalg.inv(S)
        ek = y[k] - (C @ xp)[0]; e.append(ek)
        xf = xp + (K*ek).ravel(); Pf = P - K @ C @ P
        xp = A @ xf + B.ravel()*u[k] + c; P = A @ Pf @ A.T + Q
    e = np.array(e)
    print(f"{name}: simulation RMS {sim_rms:.4f} V, fit {fit:.1f} %, one-step RMS {np.sqrt(np.mean(e[10:]**2)):.4f} V")
