"""A 1 kHz control loop with both observers inside, against a simulated arm.

What an integrator writes around fdi on a real robot, with the robot replaced by a
simulation of the paper's arm (``pin.aba`` and RK4 at 1 ms, with its Coulomb
friction): each millisecond, read the state and the wrist sensor, take the sample into
the momentum observer and then the fault observer (the torque applied over the period that
just ended; the fault observer learns only what the first holds a sensor fault), subtract
the estimate from the reading once a sensor fault is confirmed, and send the impedance
controller's torque. The
interaction force is the paper's f_ext = 30 tanh(0.2 t) N per axis; the sensor gains a
bias of [10, 8] N at 2 s, and one reading in a thousand is NaN (a dropped packet). The
loop is paced to the wall clock (``--no-pace`` runs it as fast as it can) and reports the
observers' share of each period.

    python examples/loop_1khz.py [--seconds 4] [--no-pace]
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

import fdi

ROOT = Path(__file__).resolve().parents[1]
DT = 1.0e-3  # the control period [s]
SUBSTEPS = 1  # the simulated arm's RK4 steps per period
BIAS = np.array([10.0, 8.0])  # [N], from ONSET on
ONSET = 2.0  # [s]
COULOMB = np.array([7.170, 1.734])  # the arm's Coulomb friction [N m] (Section 5.1)


def simulated_arm(robot: fdi.Robot, q, v, tau, f_ext):
    """The real arm over one period (RK4): M dv = tau - J^T f_ext - C v - g - F v - Coulomb."""
    model, data = robot.model, robot.model.createData()

    def acc(q, v):
        friction = robot.damping * v + COULOMB * np.tanh(v / 0.01)
        return pin.aba(model, data, q, v, tau - robot.jacobian(q).T @ f_ext - friction)

    h = DT / SUBSTEPS
    for _ in range(SUBSTEPS):
        a1 = acc(q, v)
        a2 = acc(pin.integrate(model, q, 0.5 * h * v), v + 0.5 * h * a1)
        v2 = v + 0.5 * h * a1
        a3 = acc(pin.integrate(model, q, 0.5 * h * v2), v + 0.5 * h * a2)
        v3 = v + 0.5 * h * a2
        a4 = acc(pin.integrate(model, q, h * v3), v + h * a3)
        v4 = v + h * a3
        q = pin.integrate(model, q, h / 6 * (v + 2 * v2 + 2 * v3 + v4))
        v = v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
    return q, v


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=4.0)
    ap.add_argument("--no-pace", action="store_true", help="do not wait for the wall clock")
    args = ap.parse_args()
    cfg = fdi.load_config(ROOT / "configs" / "reyes_kelly.yaml")
    robot = cfg.robot.build()
    observer = fdi.FaultObserver(robot, cfg.observer)
    # the momentum observer tells a sensor fault from a person pushing the arm: the PI
    # estimate learns only from a sensor fault, and is subtracted only once it is confirmed
    contact = fdi.ContactObserver(robot, cfg.momentum, DT, cfg.observer.stream)
    observer.check_declarations = False  # the contact observer checks them, and tells a
    # fault's onset from a force faster than declared
    controller = fdi.ImpedanceController(robot, cfg.controller, DT, cfg.simulation.q0)
    q, v = np.array(cfg.simulation.q0), np.zeros(robot.nv)
    p0 = robot.ee_position(q)
    hold = fdi.Reference(p0, np.zeros(robot.m), np.zeros(robot.m))
    rng = np.random.default_rng(0)
    tau_prev = None
    spent, late = [], 0
    start = time.perf_counter()
    steps = round(args.seconds / DT)
    for k in range(steps):
        t = k / 1000.0
        if not args.no_pace:  # wait for this period's tick
            while time.perf_counter() - start < t:
                pass
        # sense: the person's force, and the sensor's reading of it
        f_ext = np.full(robot.m, 30.0 * math.tanh(0.2 * t))  # Section 5.1, Eq. (1)'s sign
        reading = f_ext + (BIAS if t >= ONSET else 0.0)
        if rng.random() < 1e-3:
            reading = np.full(robot.m, np.nan)
        # diagnose
        t0 = time.perf_counter()
        c = contact.update(t, q, v, tau_prev, reading)
        est = observer.update(t, q, v, tau_prev, reading, may_adapt=c.may_adapt)
        spent.append(time.perf_counter() - t0)
        terms = robot.terms(q, v)  # the controller's (Pinocchio)
        # act: accommodate a confirmed sensor fault, and hold the reading when it was invalid
        f = reading if est.valid else np.zeros(robot.m)
        if c.accommodate:
            f = f - est.w
        out = controller.step(q, v, terms, hold, f, f)
        tau_prev = out.tau
        if not args.no_pace and time.perf_counter() - start > t + DT:
            late += 1
        q, v = simulated_arm(robot, q, v, out.tau, f_ext)
    spent_us = 1e6 * np.array(spent)
    print(f"{steps} periods of 1 ms; both observers' updates (model terms included) took:")
    p50, p99, p999 = np.percentile(spent_us, [50, 99, 99.9])
    print(f"  p50 {p50:.1f} us, p99 {p99:.1f} us, p99.9 {p999:.1f} us, max {spent_us.max():.1f} us")
    if not args.no_pace:
        print(f"  periods that overran their millisecond: {late}")
    det = observer.detection_time
    print(
        f"bias {BIAS.tolist()} N at {ONSET} s: detected at {det} s, estimate "
        f"{np.round(observer.w, 2).tolist()} N, sensor ok: {observer.sensor_ok}, diagnosis: "
        f"{contact.outcome().diagnosis} at {contact.outcome().time} s"
    )


if __name__ == "__main__":
    main()
