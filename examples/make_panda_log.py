"""Make examples/logs/panda_ft_fault.csv.gz: what a Panda with a wrist F/T sensor would log.

The run is configs/panda.yaml's fault scenario over 4 s (the bias of [20, 16, -12] N at
2 s), simulated by fdi. Its samples are then written as the robot would report them
(examples/panda_ft.yaml): the wrench in the sensor frame ``panda_hand`` with the sensor's
sign (``wrench_on_sensor``), the weight of the hand below the sensor and a tare offset
added; the torque without gravity (libfranka's convention); 0.5 % of the samples dropped
at random and a burst of 3 NaN readings at 3.5 s. Run from the repository's root:

    python examples/make_panda_log.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

import fdi
from fdi.model.sensor import WRENCH

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    cfg = fdi.load_config(ROOT / "configs" / "panda.yaml", ["simulation.horizon=4.0"])
    result = fdi.simulate(cfg, "fault")
    robot = cfg.robot.build()
    setup = fdi.load_diagnosis_config(ROOT / "examples" / "panda_ft.yaml")
    sensor = setup.sensor
    log = fdi.from_series(robot, result.series, "panda_ft")
    model, data = robot.model, robot.model.createData()
    fid = model.getFrameId(sensor.frame)
    g = np.array(model.gravity.linear)
    reading = np.zeros((len(log.t), 6))
    for k, q in enumerate(log.q):
        pin.framesForwardKinematics(model, data, q)
        S, E = data.oMf[fid], data.oMf[robot.frame_id]
        R, F = S.rotation, log.wrench[k]  # the force the arm exerts at the tcp, world axes
        hold = -sensor.tool_mass * (R.T @ g)  # the arm holds the hand up
        by_arm_f = R.T @ F + hold
        by_arm_m = -R.T @ np.cross(S.translation - E.translation, F) + np.cross(
            sensor.tool_com, hold
        )
        reading[k] = -np.concatenate([by_arm_f, by_arm_m]) + sensor.tare  # wrench_on_sensor
    tau = log.tau - np.stack([robot.gravity(q) for q in log.q])  # libfranka: without gravity
    rng = np.random.default_rng(7)
    keep = np.ones(len(log.t), dtype=bool)
    keep[rng.choice(np.arange(1, len(log.t)), size=len(log.t) // 200, replace=False)] = False
    burst = np.searchsorted(log.t, 3.5)
    reading[burst : burst + 3] = np.nan
    out = log._replace(
        t=log.t[keep],
        q=log.q[keep],
        v=log.v[keep],
        tau=tau[keep],
        wrench=reading[keep],
        columns=WRENCH,
    )
    path = fdi.write_log(ROOT / "examples" / "logs" / "panda_ft_fault.csv.gz", robot, out)
    print(
        f"{path}: {len(out.t)} samples; the simulator detected at {result.summary.detection_time} s"
    )


if __name__ == "__main__":
    main()
