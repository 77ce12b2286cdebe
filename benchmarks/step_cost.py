"""Cost per control step, side by side in one run, and the real-time factor of the paper's runs.

    python benchmarks/step_cost.py [--repeat 5] [--steps 2000]

Rows: fdi's controller step, observer update and one RK4 plant substep on the Reyes & Kelly
arm and on Panda (7 DOF, 3-D task), and the same three pieces for the 2-DOF arm written
as plain numpy with the paper's closed-form model (Section 5.1): the floor that any
Python implementation of this loop pays. Each figure is the best of ``--repeat`` timings,
taken in one process, so the ratios are what to read on a noisy machine.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

import fdi
from fdi.config import load_config
from fdi.controller import ImpedanceController
from fdi.interaction import Interaction
from fdi.trajectory import Trajectory

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "configs" / "reyes_kelly.yaml"
PANDA = ROOT / "configs" / "panda.yaml"


def best_us(fn: Callable[[], object], steps: int, repeat: int) -> float:
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(steps):
            fn()
        best = min(best, (time.perf_counter() - t0) / steps)
    return best * 1e6


# -- the closed-form floor: the paper's 2-DOF model and the same loop in plain numpy ----------
L, A1, A2, A3, G1, G2 = 0.45, 2.351, 0.084, 0.102, 38.465, 1.825
F = np.array([2.288, 0.175])


def cf_terms(q: np.ndarray, v: np.ndarray):
    c1, s1, c2, s2 = math.cos(q[0]), math.sin(q[0]), math.cos(q[1]), math.sin(q[1])
    c12, s12 = math.cos(q[0] + q[1]), math.sin(q[0] + q[1])
    m11, m12, m22 = A1 + 2 * A2 * c2, A3 + A2 * c2, A3
    det = m11 * m22 - m12 * m12
    M = np.array([[m11, m12], [m12, m22]])
    Minv = np.array([[m22, -m12], [-m12, m11]]) / det
    bias = (
        np.array(
            [
                -2 * A2 * s2 * v[0] * v[1] - A2 * s2 * v[1] ** 2 + G1 * s1 + G2 * s12,
                A2 * s2 * v[0] ** 2 + G2 * s12,
            ]
        )
        + F * v
    )
    p = L * np.array([s1 + s12, -(c1 + c12)])
    J = L * np.array([[c1 + c12, c12], [s1 + s12, s12]])
    w12 = v[0] + v[1]
    jdv = L * np.array([-s1 * v[0] ** 2 - s12 * w12**2, c1 * v[0] ** 2 + c12 * w12**2])
    return M, Minv, bias, p, J, jdv


class FloorObserver:
    """The observer's arithmetic with the closed-form terms and nothing else."""

    def __init__(self, cfg: fdi.Config) -> None:
        o, dt = cfg.observer, cfg.simulation.dt
        lam = np.asarray(o.Lambda)
        phi = np.exp(-lam * dt)
        psi = (1 - phi) / lam
        self.phq, self.phv, self.psq, self.psv = phi[:2], phi[2:], psi[:2], psi[2:]
        self.i0, self.id = psi[2:], (dt - psi[2:]) / lam[2:]
        self.L = (dt - psi[2:]) / (lam[2:] * dt)
        self.K = (0.5 * dt * dt - (dt - psi[2:]) / lam[2:]) / (lam[2:] * dt)
        self.G, self.tb, self.dt = np.asarray(o.Gamma), o.torque_bound, dt
        self.floor_dz, self.floor_det = o.dead_zone.floor, o.detection.floor
        self.lo, self.hi = o.lower, o.upper
        self.eq, self.ev, self.eps, self.w = np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2)
        self.prev = None
        self.alarm = False

    def update(self, q, v, tau, f):
        terms = cf_terms(q, v)
        if self.prev is not None:
            q0, v0, (_M, Minv, bias, _p, J, _jdv) = self.prev
            u = tau - J.T @ (f - self.w)
            dv = (v - v0) / self.dt - Minv @ (u - bias)
            dq = (q - q0) / self.dt - 0.5 * (v0 + v)
            ie = self.i0 * self.ev + self.id * dv
            self.eq = self.phq * self.eq + self.psq * dq
            self.ev = self.phv * self.ev + self.psv * dv
            self.eps = self.phv * self.eps + self.psv * (np.abs(Minv) @ self.tb)
            r = math.sqrt(self.eq @ self.eq + self.ev @ self.ev)
            eps = math.sqrt(self.eps @ self.eps)
            self.alarm |= r > eps + self.floor_det
            if r > eps + self.floor_dz and self.alarm:
                GJM = self.G @ (J @ Minv)
                MJt = Minv @ J.T
                dw = np.linalg.solve(np.eye(2) + GJM @ (self.K[:, None] * MJt), GJM @ ie)
                w = np.minimum(np.maximum(self.w + dw, self.lo), self.hi)
                self.ev = self.ev - self.L * (MJt @ (w - self.w))
                self.w = w
        self.prev = (q.copy(), v.copy(), terms)
        return self.w.copy()


def floor_controller(q, v, ref, f, z, Md_inv, Kp, Kv, A_acc):
    M, _Minv, bias, p, J, jdv = cf_terms(q, v)
    xi = ref.p - p - z[:2]
    dxi = ref.dp - J @ v - z[2:]
    a = ref.ddp - (A_acc @ z + Md_inv @ f) + Md_inv @ (Kp @ xi + Kv @ dxi)
    return M @ np.linalg.solve(J, a - jdv) + bias + J.T @ f


def floor_substep(q, v, tau, f, h, fc):
    def acc(q, v):
        _M, Minv, bias, _p, J, _jdv = cf_terms(q, v)
        s = np.tanh(v / 0.01)
        return Minv @ (tau - bias - J.T @ f - (fc[0] + fc[1] * s) * s)

    a1 = acc(q, v)
    a2 = acc(q + 0.5 * h * v, v + 0.5 * h * a1)
    a3 = acc(q + 0.5 * h * (v + 0.5 * h * a1), v + 0.5 * h * a2)
    a4 = acc(q + h * (v + 0.5 * h * a2), v + h * a3)
    v2, v3, v4 = v + 0.5 * h * a1, v + 0.5 * h * a2, v + h * a3
    return q + h / 6 * (v + 2 * v2 + 2 * v3 + v4), v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)


# -- fdi's pieces on any arm -----------------------------------------------------------------
def fdi_pieces(cfg: fdi.Config, robot: fdi.Robot, q: np.ndarray):
    rng = np.random.default_rng(0)
    v = rng.normal(0, 0.2, robot.nv)
    T = robot.terms(q, v)
    traj = Trajectory(cfg.trajectory, T.p)
    human = Interaction(cfg.interaction, T.p)
    ref = traj(0.5)
    ctrl = ImpedanceController(robot, cfg.controller, cfg.simulation.dt, q)
    obs = fdi.FaultObserver(robot, cfg.observer, cfg.simulation.dt)
    plant = fdi.Plant(robot, cfg.plant)
    tau, f = T.bias.copy(), np.full(robot.m, 5.0)
    obs.update(q, v, None, None)
    return {
        "terms": lambda: robot.terms(q, v),
        "controller step (incl. terms)": lambda: ctrl.step(q, v, robot.terms(q, v), ref, f, f),
        "observer update (incl. terms)": lambda: obs.update(q, v, tau, f),
        "plant RK4 substep": lambda: plant.step(0.5, q, v, tau, cfg.simulation.dt, human),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--steps", type=int, default=2000)
    args = ap.parse_args()

    cfg = load_config(PAPER)
    rk = cfg.robot.build()
    q2 = cfg.simulation.q0.copy()
    pcfg = load_config(PANDA)
    panda = pcfg.robot.build()
    rows = {
        "reyes_kelly": fdi_pieces(cfg, rk, q2),
        "panda": fdi_pieces(pcfg, panda, pcfg.simulation.q0.copy()),
    }
    # the floor, on the same state
    v = np.random.default_rng(0).normal(0, 0.2, 2)
    c = cfg.controller
    Md_inv = np.linalg.inv(c.Md)
    flt = ImpedanceController(rk, c, cfg.simulation.dt, q2).filter
    ref = Trajectory(cfg.trajectory, rk.ee_position(q2))(0.5)
    f, tau = np.full(2, 5.0), cf_terms(q2, v)[2].copy()
    fobs = FloorObserver(cfg)
    fobs.update(q2, v, None, None)
    fc = (
        0.5 * (cfg.plant.coulomb_positive + cfg.plant.coulomb_negative),
        0.5 * (cfg.plant.coulomb_positive - cfg.plant.coulomb_negative),
    )
    floor = {
        "terms": lambda: cf_terms(q2, v),
        "controller step (incl. terms)": lambda: floor_controller(
            q2, v, ref, f, flt.z, Md_inv, c.Kp, c.Kv, flt._A_acc
        ),
        "observer update (incl. terms)": lambda: fobs.update(q2, v, tau, f),
        "plant RK4 substep": lambda: floor_substep(q2, v, tau, f, cfg.simulation.dt, fc),
    }
    print(f"cost per call [us], best of {args.repeat} x {args.steps} calls, one process")
    print(f"{'piece':<32} {'2-DOF floor':>12} {'fdi 2-DOF':>10} {'ratio':>6} {'fdi Panda':>10}")
    for piece in floor:
        t_floor = best_us(floor[piece], args.steps, args.repeat)
        t_rk = best_us(rows["reyes_kelly"][piece], args.steps, args.repeat)
        t_p = best_us(rows["panda"][piece], args.steps, args.repeat)
        print(f"{piece:<32} {t_floor:>12.1f} {t_rk:>10.1f} {t_rk / t_floor:>6.2f} {t_p:>10.1f}")

    print("\nreal-time factor of the paper's three 10 s runs (healthy, fault, accommodated)")
    print(f"  {'config':<24} {'separately':>11} {'fdi-sim (shared prefix)':>24}")
    for name, path, ideal in (
        ("reyes_kelly.yaml", PAPER, False),
        ("reyes_kelly_ideal.yaml", ROOT / "configs" / "reyes_kelly_ideal.yaml", True),
    ):
        c = load_config(path)
        robot = c.robot.build()
        sim_time = 3 * c.simulation.horizon
        best_sep = best_all = 0.0
        for _ in range(max(1, args.repeat // 2)):
            t0 = time.perf_counter()
            for sc in fdi.SCENARIOS:
                fdi.simulate(c, sc, ideal=ideal, robot=robot)
            best_sep = max(best_sep, sim_time / (time.perf_counter() - t0))
            t0 = time.perf_counter()
            for _r in fdi.simulate_all(c, ideal=ideal, robot=robot):
                pass
            best_all = max(best_all, sim_time / (time.perf_counter() - t0))
        print(f"  {name:<24} {best_sep:>10.1f}x {best_all:>23.1f}x")
    t0 = time.perf_counter()
    for sc in fdi.SCENARIOS:
        fdi.simulate(pcfg, sc, robot=panda)
    rtf = 3 * pcfg.simulation.horizon / (time.perf_counter() - t0)
    print(f"  {'panda.yaml':<24} {rtf:5.1f}x real time (once)")


if __name__ == "__main__":
    main()
