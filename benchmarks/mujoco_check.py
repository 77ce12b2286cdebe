"""The diagnosis on a plant fdi did not write: MuJoCo, in a 1 kHz loop (docs/contact.md).

The arm of a shipped config (by default Panda) is handed to MuJoCo from Pinocchio's model
of its URDF by ``fdi.world.mujoco_model.mjcf`` (the MJCF of ``plant.engine: mujoco``):
each joint's placement, axis and link inertia, exact (no mass error), with the config's
Coulomb friction as MuJoCo's joint ``frictionloss`` (its own constraint model, which fdi's
observers do not know) and the URDF's damping. Unlike ``plant.engine: mujoco``, this loop
is the online one: ``fdi.Diagnoser`` on the raw reading, as an integrator would call it.
MuJoCo integrates the arm (RK4, two steps per period) with its own dynamics and Jacobians. fdi's
``Diagnoser`` (the momentum observer first, the PI estimate learning only what it
explains, subtracted once a sensor fault is confirmed) and ``ImpedanceController.update``
run in the loop as an integrator would run them (docs/integrators.md).

Runs (the event at 1 s, 0.8 s after it, the person's force the config's): none; the
config's bias; a push on every link the sensor does not see (30 N downward, 3 cm off the
link's origin, for 0.4 s), the sensor's own link included; 15, 30 and 60 N downward on
the link before the sensor's; a 100 N impact at the tool for 20 ms. Printed per run: the
first diagnosis held, its time, the final one, the link named, the PI observer's alarm
and what it learned. Needs the ``mujoco`` extra (``pip install ".[mujoco]"``).

    python mujoco_check.py [--arm panda]
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import mujoco
import numpy as np

import fdi
from fdi.observers.momentum_params import contact_candidates, link_name
from fdi.world.mujoco_model import mjcf as model_mjcf
from fdi.world.mujoco_model import model_agreement

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
DT, SUB = 1.0e-3, 2  # the control period [s], MuJoCo steps in it
ONSET, AFTER, PUSH = 1.0, 0.8, 0.4  # [s]


def mjcf(robot: fdi.Robot, coulomb: np.ndarray, limits: bool = False) -> str:
    """MuJoCo's model of the arm, as ``plant.engine: mujoco`` writes it
    (``fdi.world.mujoco_model``); limits: the URDF's position limits as MuJoCo's."""
    n = robot.nv
    return model_mjcf(
        robot, timestep=DT / SUB, frictionloss=coulomb, armature=np.zeros(n), limits=limits
    )


def agreement(arm: str) -> str:
    """MuJoCo's M, g and C v against Pinocchio's at 10 random states: the model handed over
    is the URDF's arm."""
    robot = fdi.load_config(CONFIGS / f"{arm}.yaml").robot.build()
    a = model_agreement(robot, mjcf(robot, np.zeros(robot.nv)))
    return (
        f"M within {a.mass:.1e}, g within {a.gravity:.1e} and C v within {a.coriolis:.1e} of "
        f"Pinocchio's (relative, max over {a.states} random states)"
    )


def run(arm: str, name: str, over: dict, extra: tuple[str, ...] = ()) -> dict:
    """One run; extra: config overrides. over: the run's events ('bias', 'push',
    'impact'), 'limits' (MuJoCo's joint limits on), 'raw' (the controller takes the raw
    reading: no accommodation) and 'horizon' [s] after the event (else AFTER)."""
    cfg = fdi.load_config(CONFIGS / f"{arm}.yaml", [f"fault.onset={ONSET}", *extra])
    robot = cfg.robot.build()
    coulomb = np.asarray(cfg.plant.coulomb_positive, dtype=float)
    mm = mujoco.MjModel.from_xml_string(mjcf(robot, coulomb, bool(over.get("limits"))))
    md = mujoco.MjData(mm)
    q0 = np.array(cfg.simulation.q0, dtype=float)
    md.qpos[:] = q0
    mujoco.mj_forward(mm, md)
    ee = robot.model.frames[robot.frame_id]
    tool_body, tool_at = ee.parentJoint, ee.placement.translation  # joint j is body "j{j}"
    # the integrator's path: the whole diagnosis in one call, the controller on its
    # corrected force, the model terms computed once for both (docs/integrators.md)
    diagnoser = fdi.Diagnoser(robot, cfg.observer, None, cfg.momentum, cfg.accommodation, DT)
    controller = fdi.ImpedanceController(robot, cfg.controller, DT, cfg.simulation.q0)
    amp = np.asarray(cfg.interaction.amplitude, dtype=float)
    bias = np.asarray(cfg.fault.value, dtype=float) if over.get("bias") else np.zeros(robot.m)
    jacp, jacr = np.zeros((3, mm.nv)), np.zeros((3, mm.nv))
    tau_prev, alarm, accommodated = None, False, False
    lo, hi = robot.limits
    at_stop = held = 0

    def at(body: int, offset: np.ndarray) -> np.ndarray:
        b = mm.body(f"j{body}").id
        return md.xpos[b] + md.xmat[b].reshape(3, 3) @ offset

    def jac(body: int, point: np.ndarray) -> np.ndarray:
        mujoco.mj_jac(mm, md, jacp, jacr, point, mm.body(f"j{body}").id)
        return jacp.copy()

    for k in range(round((ONSET + over.get("horizon", AFTER)) / DT) + 1):
        t = k * DT
        mujoco.mj_kinematics(mm, md)  # mj_step leaves the frames of the state before it
        mujoco.mj_comPos(mm, md)
        q, v = md.qpos.copy(), md.qvel.copy()
        # the person at the tool: the config's tanh, Eq. (1)'s sign, and an impact
        f_ext = amp * math.tanh(cfg.interaction.rate * t)
        if "impact" in over and ONSET <= t < ONSET + 0.02:
            f_ext = f_ext + over["impact"]
        reading = f_ext + (bias if t >= ONSET else 0.0)
        d = diagnoser.update(t, q, v, tau_prev, reading)
        alarm |= d.alarm
        accommodated |= d.accommodated
        at_stop += bool(np.any((q < lo) | (q > hi)))
        held += d.at_limit
        f_in, f_ff = (d.f, d.f) if over.get("raw") else (d.corrected, d.corrected_feedforward)
        tau_prev = controller.update(t, q, v, f_in, f_ff, diagnoser.terms).copy()
        tau = tau_prev - jac(tool_body, at(tool_body, tool_at)).T @ f_ext
        if "push" in over and ONSET <= t < ONSET + PUSH:
            j, offset, force = over["push"]
            tau = tau + jac(j, at(j, offset)).T @ force
        md.qfrc_applied[:] = tau
        for _ in range(SUB):
            mujoco.mj_step(mm, md)
    o = diagnoser.outcome()
    assert o is not None
    observer = diagnoser.observer
    return {
        "run": name,
        "diagnosis": o.diagnosis,
        "time": o.time,
        "final": o.final,
        "changes": len(o.changes),
        "link": o.contact_link,
        "pi_alarm": alarm,
        "accommodated": accommodated,
        "w": float(np.linalg.norm(observer.w)),
        "w_error": float(np.linalg.norm(observer.w - bias)),
        "at_stop": at_stop,
        "held": held,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arm", default="panda")
    args = ap.parse_args()
    robot = fdi.load_config(CONFIGS / f"{args.arm}.yaml").robot.build()
    joints = [int(j) for j in contact_candidates(robot)]
    down = np.array([0.0, 0.0, -1.0])
    off = np.array([0.03, 0.0, 0.0])
    plan = [("none", {}), ("bias", {"bias": True})]
    plan += [(f"push 30 N {link_name(robot, j)}", {"push": (j, off, 30.0 * down)}) for j in joints]
    before = joints[-2]
    plan += [
        (f"push {s:g} N {link_name(robot, before)}", {"push": (before, off, s * down)})
        for s in (15.0, 60.0)
    ]
    plan.append(("impact 100 N at the tool", {"impact": 100.0 * np.eye(robot.m)[0]}))
    start = time.perf_counter()
    print(f"## {args.arm} on MuJoCo {mujoco.__version__}\n")
    print(f"the same arm: {agreement(args.arm)}\n")
    cols = ("run", "diagnosis (first, at)", "final", "link", "PI alarm", "accommodated")
    print("| " + " | ".join(cols) + " | ‖w‖ [N] | ‖w − bias‖ [N] |")
    print("|---|---|---|---|---|---|---|---|")
    for name, over in plan:
        r = run(args.arm, name, over)
        at = f" at {r['time']:.3f} s" if r["time"] is not None else ""
        print(
            f"| {name} | {r['diagnosis']}{at} | {r['final']} | {r['link'] or '-'} | "
            f"{'yes' if r['pi_alarm'] else 'no'} | {'yes' if r['accommodated'] else 'no'} | "
            f"{r['w']:.2f} | {r['w_error']:.2f} |"
        )
    print(f"\n({time.perf_counter() - start:.0f} s on this machine)")


if __name__ == "__main__":
    main()
