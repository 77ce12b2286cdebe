"""The paper's whole scheme in a user's own 1 kHz loop, against a plant fdi did not write.

What an integrator writes around fdi on a real robot, with the robot replaced by the
user's own simulation of the paper's arm (``pin.aba`` and RK4 at 1 ms, with its Coulomb
friction, written here and not fdi's plant). Each millisecond: read the state and the
wrist sensor, give the sample to ``fdi.Diagnoser`` (the torque applied over the period
that just ended), and send the torque ``fdi.ImpedanceController`` computes from the
diagnoser's corrected force (the estimate subtracted once a sensor fault is confirmed).
Both are built from the shipped config alone. The interaction force is the paper's
f_ext = 30 tanh(0.2 t) N per axis; the sensor gains a bias of [10, 8] N at 2 s, and one
reading in a thousand is NaN (a dropped packet). The loop is paced to the wall clock
(``--no-pace`` runs it as fast as it can) and reports the diagnosis's share of each period.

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


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=4.0)
    ap.add_argument("--no-pace", action="store_true", help="do not wait for the wall clock")
    args = ap.parse_args(argv)
    config = ROOT / "configs" / "reyes_kelly.yaml"
    diagnoser = fdi.Diagnoser.from_config(config)  # sensor, both observers, accommodation
    controller = fdi.ImpedanceController.from_config(config)  # holds the first sample's pose
    robot = diagnoser.robot
    q, v = robot.integrate(robot.neutral(), np.array([-0.5, 1.5])), np.zeros(robot.nv)
    rng = np.random.default_rng(0)
    tau = None
    spent, late, errors = [], 0, []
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
        # diagnose, and act on the corrected force (the model terms computed once, shared)
        t0 = time.perf_counter()
        d = diagnoser.update(t, q, v, tau, reading)
        spent.append(time.perf_counter() - t0)
        if d.valid:  # an invalid reading: keep the last torque for this period
            tau = controller.update(
                t, q, v, d.corrected, d.corrected_feedforward, diagnoser.terms
            ).copy()
        elif tau is None:
            tau = np.zeros(robot.nv)
        errors.append(np.linalg.norm(controller.state.error))
        if not args.no_pace and time.perf_counter() - start > t + DT:
            late += 1
        q, v = simulated_arm(robot, q, v, tau, f_ext)
    spent_us = 1e6 * np.array(spent)
    p50, p99, p999 = np.percentile(spent_us, [50, 99, 99.9])
    out = diagnoser.outcome()
    result = {
        "detection_time": d.detection_time,
        "w": d.w.tolist(),
        "diagnosis": out.diagnosis if out else None,
        "diagnosis_time": out.time if out else None,
        "accommodated": d.accommodated,
        "sensor_ok": d.sensor_ok,
        "error_final": float(errors[-1]),
        "p50_us": float(p50),
    }
    print(f"{steps} periods of 1 ms; Diagnoser.update (model terms included) took:")
    print(f"  p50 {p50:.1f} us, p99 {p99:.1f} us, p99.9 {p999:.1f} us, max {spent_us.max():.1f} us")
    if not args.no_pace:
        print(f"  periods that overran their millisecond: {late}")
    print(
        f"bias {BIAS.tolist()} N at {ONSET} s: detected at {d.detection_time} s, estimate "
        f"{np.round(d.w, 2).tolist()} N, diagnosis: {result['diagnosis']} at "
        f"{result['diagnosis_time']} s, accommodated: {d.accommodated}, impedance error "
        f"{1e3 * errors[-1]:.2f} mm"
    )
    return result


if __name__ == "__main__":
    main()
