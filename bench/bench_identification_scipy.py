"""pdcal's bundle identification against scipy.optimize.least_squares on the same residuals.

The problem is the bundle's: the free kinematic errors of pdcal's bundle result plus the
base-to-tracker pose (rotation vector + translation), residuals on the raw reflector points of
every repeat, (R_bt (P + R M_k) + t_bt - m) / sigma(|m|), the other errors held at the linear
values. Both use the engine's kinematics (pdcal.fk, and for scipy's analytic Jacobian the
engine's exact_sensitivity); scipy starts where the bundle starts (the linear result). The
ratio is measured in one process: (pdcal linear + scipy) / pdcal bundle, end to end.

    python bench/bench_identification_scipy.py [MEAS.csv] [repetitions]
"""
from __future__ import annotations

import csv
import json
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

import pdcal
from pdcal import _core

ROOT = Path(__file__).resolve().parents[1]


def rot_xyz(a: float, b: float, c: float) -> np.ndarray:
    return Rotation.from_euler("XYZ", [a, b, c]).as_matrix()


def skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def left_jacobian(w: np.ndarray) -> np.ndarray:
    t = np.linalg.norm(w)
    W = skew(w)
    if t < 1e-8:
        return np.eye(3) + 0.5 * W
    return np.eye(3) + (1 - np.cos(t)) / t**2 * W + (t - np.sin(t)) / t**3 * W @ W


class Problem:
    def __init__(self, meas: Path, linear: pdcal.Calibration, free: np.ndarray) -> None:
        self.mech = pdcal.Mechanism()
        self.layout = np.array(json.loads(self.mech.to_json())["tool"]["reflectors_mm"]).T  # 3 x 3 columns M1..M3
        with open(meas, newline="") as f:
            rows = [r for r in csv.DictReader(f) if r["set"] == "identify"]
        cfgs = sorted({int(r["config"]) for r in rows})
        self.q = np.array([[float(next(r for r in rows if int(r["config"]) == c)[f"g{i}_mm"]) for i in range(1, 6)]
                           for c in cfgs])
        self.cfg_of_row = np.array([cfgs.index(int(r["config"])) for r in rows])
        self.m = np.array([[[float(r[f"m{k}{c}_mm"]) for c in "xyz"] for k in (1, 2, 3)] for r in rows])  # n x 3 x 3
        self.sigma = 0.015 + 0.0005 * np.linalg.norm(self.m, axis=2) / 1000.0  # n x 3
        self.e0 = linear.errors.copy()
        self.free = free
        Tbt = np.linalg.inv(linear.tracker_to_base)
        self.R0 = Tbt[:3, :3]
        self.x0 = np.concatenate([linear.errors[free], np.zeros(3), Tbt[:3, 3]])
        self._X = None

    def unpack(self, x: np.ndarray):
        e = self.e0.copy()
        k = len(self.free)
        e[self.free] = x[:k]
        w = x[k:k + 3]
        Rbt = Rotation.from_rotvec(w).as_matrix() @ self.R0
        return e, w, Rbt, x[k + 3:k + 6]

    def tool(self, e: np.ndarray):
        r = pdcal.fk(self.q, errors=e, check_limits=False, starts=self._X)
        self._X = r.X
        return r.X, r.tool

    def residuals(self, x: np.ndarray) -> np.ndarray:
        e, _, Rbt, t = self.unpack(x)
        _, tool = self.tool(e)
        out = np.empty((len(self.m), 3, 3))
        for j, tp in enumerate(tool):
            R = rot_xyz(*tp[3:])
            pb = tp[:3, None] + R @ self.layout  # 3 x 3
            out[self.cfg_of_row == j] = (Rbt @ pb + t[:, None]).T[None] - self.m[self.cfg_of_row == j]
        return (out / self.sigma[:, :, None]).ravel()

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        e, w, Rbt, _ = self.unpack(x)
        X, _ = self.tool(e)
        k = len(self.free)
        Jl = left_jacobian(w)
        J = np.empty((len(self.m), 3, 3, k + 6))
        for j in range(len(self.q)):
            s = _core.exact_sensitivity(self.mech, e, X[j], self.q[j], "paper")
            dP, dT, P, R = s["dtool"][:3], s["dTheta"], s["P"], s["R"]
            rows = self.cfg_of_row == j
            for r in range(3):
                RM = R @ self.layout[:, r]
                J[rows, r, :, :k] = (Rbt @ (dP - skew(RM) @ dT))[:, self.free]
                J[rows, r, :, k:k + 3] = -skew(Rbt @ (P + RM)) @ Jl
                J[rows, r, :, k + 3:] = np.eye(3)
        return (J / self.sigma[:, :, None, None]).reshape(-1, k + 6)


def best_of(f, reps: int) -> float:
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def main() -> int:
    meas = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "data" / "tracker-sim-A" / "measurements.csv"
    reps = int(sys.argv[2]) if len(sys.argv) > 2 else 7
    bundle = pdcal.identify(meas, method="bundle")
    linear = pdcal.identify(meas, method="linear")
    free = bundle.identified_indices
    t_bundle = best_of(lambda: pdcal.identify(meas, method="bundle"), reps)
    t_linear = best_of(lambda: pdcal.identify(meas, method="linear"), reps)

    results = {}
    for jac in ("analytic", "2-point"):
        res = None

        def solve() -> None:
            nonlocal res
            p = Problem(meas, linear, free)
            res = least_squares(p.residuals, p.x0, jac=p.jacobian if jac == "analytic" else "2-point",
                                method="trf", x_scale="jac", ftol=1e-10, xtol=1e-10, gtol=1e-12)

        t = best_of(solve, max(1, reps // 2))
        assert res is not None
        results[jac] = (t, res)

    print(f"30 identification configurations x 3 repeats ({meas.name}); median of {reps} runs")
    print(f"pdcal bundle (linear start, identifiability, Ceres, covariance): {t_bundle * 1e3:8.2f} ms, "
          f"cost {bundle.summary['final_cost']:.6f}, {bundle.summary['iterations']} iterations")
    print(f"pdcal linear (the common start):                               {t_linear * 1e3:8.2f} ms")
    for jac, (t, res) in results.items():
        total = t_linear + t
        print(f"scipy least_squares ({jac:8s} Jacobian) from the linear start: {t * 1e3:8.2f} ms, "
              f"cost {res.cost:.6f}, {res.nfev} evaluations; (linear + scipy) / pdcal bundle = {total / t_bundle:6.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
