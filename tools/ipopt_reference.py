#!/usr/bin/env python3
"""IPOPT's answers to recorded safety-filter problems: the fixture's reference, for any problem set.

Solves, for every row of a problems CSV (`k, x0..x11, udes0_N..udes3_N`, as written by
`safeflight record-problems` or in `shared/fixtures/psf_replay/problems.csv`), the problem that
`shared/fixtures/psf_replay/README.md` states (the paper's eq. 7 in CasADi + IPOPT, multiple
shooting, exact Hessian, tol 1e-8, warm-started from the previous solution shifted by one
stage), and writes the rows again with `ipopt_u0_N..ipopt_u3_N` (replaced if present), so that
`safeflight replay-filter OUT.csv` prints how the filter agrees with IPOPT on them, and with
`ipopt_excess`: how far IPOPT's plan, its inputs rolled out from the problem's state, leaves
the problem's bounds (0 when it keeps them; IPOPT accepts up to its tolerance).

    pip install casadi numpy
    python3 tools/ipopt_reference.py problems.csv --out problems_ipopt.csv

Not part of the build or the tests (CasADi is not a dependency of safeflight). On the fixture's
own problems it reproduces the recorded answers: median difference 2e-14 N, 499 of 500 within
1e-6 N, k = 103 at 1.5e-3 N (a local optimum IPOPT reaches by a sensitive path; 2026-12-18,
CasADi 3.8.2).
"""
import argparse
import csv
import sys
import time

try:
    import casadi as ca
    import numpy as np
except ImportError as e:  # pragma: no cover
    sys.exit(f"ipopt_reference.py needs casadi and numpy (pip install casadi numpy): {e}")

# The fixture's problem (its README): the cf2x of MODEL.md, one RK4 step of 0.02 s per stage.
MASS, INERTIA, ARM = 0.027, (1.4e-5, 1.4e-5, 2.17e-5), 0.0397
KM_KF, GRAVITY, DT, T = 7.94e-12 / 3.16e-10, 9.81, 0.02, 20
U_MAX, U_HOVER = 0.148829, 0.027 * 9.81 / 4
ANGLES = np.array([0.2, 0.05, 0.2])  # roll, pitch, yaw bounds, stages 1..T
TERMINAL_SPEED, TERMINAL_RATE = 0.1, 0.1


def dynamics(x, u):
    v, (phi, th, psi), w = x[3:6], (x[6], x[7], x[8]), x[9:12]
    a = ARM / np.sqrt(2)
    tau = ca.vertcat(a * (u[0] + u[1] - u[2] - u[3]), a * (-u[0] + u[1] + u[2] - u[3]),
                     KM_KF * (-u[0] + u[1] - u[2] + u[3]))
    cph, sph, cth, sth, cps, sps = ca.cos(phi), ca.sin(phi), ca.cos(th), ca.sin(th), ca.cos(psi), ca.sin(psi)
    z_body = ca.vertcat(cps * sth * cph + sps * sph, sps * sth * cph - cps * sph, cth * cph)
    acc = z_body * ca.sum1(u) / MASS - ca.vertcat(0, 0, GRAVITY)
    jw = ca.vertcat(INERTIA[0] * w[0], INERTIA[1] * w[1], INERTIA[2] * w[2])
    wdot = (tau - ca.cross(w, jw)) / ca.DM(INERTIA)
    p, q, r = w[0], w[1], w[2]
    euler = ca.vertcat(p + sph * ca.tan(th) * q + cph * ca.tan(th) * r, cph * q - sph * r, (sph * q + cph * r) / cth)
    return ca.vertcat(v, acc, euler, wdot)


def rk4_step():
    x, u = ca.MX.sym("x", 12), ca.MX.sym("u", 4)
    k1 = dynamics(x, u)
    k2 = dynamics(x + DT / 2 * k1, u)
    k3 = dynamics(x + DT / 2 * k2, u)
    k4 = dynamics(x + DT * k3, u)
    return ca.Function("F", [x, u], [x + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])


def plan_excess(f, x, inputs_n):
    """The largest amount by which the rollout of `inputs_n` (4 x T, [N]) from `x` leaves the
    angle bounds (stages 1..T) or the terminal speed and rate bounds (0 if it leaves none)."""
    worst = 0.0
    for i in range(T):
        x = np.array(f(x, inputs_n[:, i])).flatten()
        worst = max(worst, float(np.max(np.abs(x[6:9]) - ANGLES)))
    worst = max(worst, float(np.max(np.abs(x[3:6]) - TERMINAL_SPEED)), float(np.max(np.abs(x[9:12]) - TERMINAL_RATE)))
    return worst


def build():
    f = rk4_step()
    opti = ca.Opti()
    xs, ws = opti.variable(12, T + 1), opti.variable(4, T)  # inputs in hover units
    x0, w_des = opti.parameter(12), opti.parameter(4)
    opti.subject_to(xs[:, 0] == x0)
    for i in range(T):
        opti.subject_to(xs[:, i + 1] == f(xs[:, i], ws[:, i] * U_HOVER))
        opti.subject_to(opti.bounded(0, ws[:, i], U_MAX / U_HOVER))
    for i in range(1, T + 1):
        opti.subject_to(opti.bounded(-ANGLES, xs[6:9, i], ANGLES))
    opti.subject_to(opti.bounded(-TERMINAL_SPEED, xs[3:6, T], TERMINAL_SPEED))
    opti.subject_to(opti.bounded(-TERMINAL_RATE, xs[9:12, T], TERMINAL_RATE))
    opti.minimize(ca.sumsqr(ws[:, 0] - w_des))
    opti.solver("ipopt", {"print_time": 0}, {"tol": 1e-8, "print_level": 0})
    return opti, xs, ws, x0, w_des


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("problems")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    with open(args.problems, newline="") as fh:
        reader = csv.DictReader(fh)
        rows, fields = list(reader), list(reader.fieldnames or [])
    for col in ["k"] + [f"x{i}" for i in range(12)] + [f"udes{m}_N" for m in range(4)]:
        if col not in fields:
            sys.exit(f"{args.problems}:1: no column `{col}`")
    added = [f"ipopt_u{m}_N" for m in range(4)] + ["ipopt_excess"]
    out_fields = fields + [c for c in added if c not in fields]
    opti, xs, ws, x0, w_des = build()
    f = rk4_step()
    prev, failed, times = None, 0, []
    for line, row in enumerate(rows, start=2):
        try:
            x = np.array([float(row[f"x{i}"]) for i in range(12)])
            ud = np.array([float(row[f"udes{m}_N"]) for m in range(4)]) / U_HOVER
        except ValueError as e:
            sys.exit(f"{args.problems}:{line}: {e}")
        opti.set_value(x0, x)
        opti.set_value(w_des, ud)
        if prev is None:
            opti.set_initial(xs, np.tile(x[:, None], (1, T + 1)))
            opti.set_initial(ws, np.ones((4, T)))
        else:
            px, pw = prev
            opti.set_initial(xs, np.hstack([px[:, 1:], px[:, -1:]]))
            opti.set_initial(ws, np.hstack([pw[:, 1:], pw[:, -1:]]))
        started = time.perf_counter()
        try:
            sol = opti.solve()
        except RuntimeError:
            sol, failed = opti.debug, failed + 1
        times.append(time.perf_counter() - started)
        prev = (np.array(sol.value(xs)), np.array(sol.value(ws)).reshape(4, T))
        for m in range(4):
            row[f"ipopt_u{m}_N"] = repr(float(prev[1][m, 0] * U_HOVER))
        row["ipopt_excess"] = repr(plan_excess(f, x, prev[1] * U_HOVER))
    with open(args.out, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=out_fields)
        w.writeheader()
        w.writerows(rows)
    times.sort()
    print(f"{len(rows)} problems to {args.out}: IPOPT solved {len(rows) - failed}, failed {failed} "
          f"(its last iterate written); median {1e3 * times[len(times) // 2]:.1f} ms, max {1e3 * times[-1]:.1f} ms")


if __name__ == "__main__":
    main()
