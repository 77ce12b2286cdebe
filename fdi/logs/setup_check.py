"""Setup mistakes found in a log: the sensor's sign, frame, tool and tare, the torque
convention and the velocity units, each named with its evidence in numbers.

The joints see the wrist force without the sensor: Eq. (1) makes the external torque
-J^T f, and the generalized-momentum observer given no reading estimates it (no
acceleration needed; its residual r -> -J^T f through a 1/K filter). Over the samples
where the arm is slow (its filter's lag and the model's errors least), the force the joints
imply, f_j = -(J^T)^+ r, is compared with the reading converted as configured, and with
the reading converted under each alternative: the opposite sign, the rotation of the frame
that fits best, the tool's mass and centre of mass and the tare fitted, and the other
torque convention. The configured setup holds when its misfit is within what the declared
uncertainty lets the joints resolve (the momentum bound through (J^T)^+); otherwise the
alternative that explains most of the misfit is named. The velocity's units are checked
against the positions' differences. docs/integrators.md ("Setup checks") is the guide.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from ..core.schema import Section
from ..model.robot import Robot, frame_id
from ..model.sensor import TASK_FRAME, SensorConfig, SensorModel
from ..observers.momentum_observer import ContactObserver
from ..observers.momentum_params import MomentumConfig, parse_momentum
from ..observers.pi_params import ObserverConfig
from .schema import LogData

__all__ = ["SLOW", "check_setup"]

SLOW = 0.2  # [rad/s] every joint slower than this: a sample the check reads
MAX_SAMPLES = 400  # the slow samples the fits read, evenly spread
EARLY_ALARM = 0.5  # [s] an alarm this early may be the mistake itself: read past it,
EARLY_WINDOW = 1.0  # [s] over the log's first second
WINDOW = 30.0  # [s] the check reads the log's start: a setup mistake shows from the first sample
BETTER = 0.5  # an alternative is named when its misfit is below this share of the setup's
UNIT_SCALES = {"rad/s": 1.0, "deg/s": 180.0 / math.pi, "rpm": 30.0 / math.pi}


def _residuals(
    robot: Robot, obs: ObserverConfig, mom: MomentumConfig, log: LogData, tau: np.ndarray
) -> np.ndarray:
    """(N, n): the momentum residual given no reading, NaN where a sample was invalid or
    the observer restarted (at the start and after a gap)."""
    period = float(np.median(np.diff(log.t))) if len(log.t) > 1 else 1.0e-3
    c = ContactObserver(robot, mom, period, obs.stream)
    c.warn = False  # the diagnosis itself reports the declarations
    r = np.full((len(log.t), robot.nv), np.nan)
    zero = np.zeros(robot.m)
    for k in range(len(log.t)):
        e = c.update(log.t[k], log.q[k], log.v[k], tau[k - 1] if k else None, zero)
        if e.valid and not e.gap:
            r[k] = e.residual
    return r


def _joint_forces(
    robot: Robot, mom: MomentumConfig, log: LogData, r: np.ndarray, rows: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(f_j (N, m): the force the joints imply at the rows, NaN elsewhere; res (len(rows), 2):
    what the declared uncertainty blurs it by [N], the torque bound's part and the mass
    error's, each through (J^T)^+)."""
    f_j = np.full((len(log.t), robot.m), np.nan)
    res = np.zeros((len(rows), 2))
    u = mom.uncertainty
    for i, k in enumerate(rows):
        JT_pinv = np.linalg.pinv(robot.jacobian(log.q[k]).T)  # (m, n)
        f_j[k] = -JT_pinv @ r[k]
        mass = u.mass_error * np.abs(robot.gravity(log.q[k]))
        res[i] = np.linalg.norm(JT_pinv @ u.torque_bound), np.linalg.norm(JT_pinv @ mass)
    return f_j, res


def _head(log: LogData, k: int) -> LogData:
    """The first k samples of log."""
    return log._replace(
        t=log.t[:k], q=log.q[:k], v=log.v[:k], tau=log.tau[:k], wrench=log.wrench[:k]
    )


def _misfit(model: SensorModel, log: LogData, rows: np.ndarray, f_j: np.ndarray) -> float:
    """RMS of |reading as task force - joints' force| over rows [N]."""
    d = [model.to_task(log.q[k], log.wrench[k]) - f_j[k] for k in rows]
    return float(np.sqrt(np.mean(np.sum(np.square(d), axis=1))))


def _affine(robot: Robot, cfg: SensorConfig, q: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(m, 11): the task force of reading w at q is A[:, 1:] theta + A[:, 0], exactly, in
    theta = (tare (6,), tool mass, mass * com (3,)) (the moment of the tool's weight is
    linear in mass * com)."""
    base = dataclasses.replace(cfg, tool_mass=0.0, tool_com=np.zeros(3), tare=np.zeros(6))

    def f(**kw: Any) -> np.ndarray:
        return SensorModel(robot, dataclasses.replace(base, **kw)).to_task(q, w)

    b = f()
    cols = [b]
    for i in range(6):
        tare = np.zeros(6)
        tare[i] = 1.0
        cols.append(f(tare=tare) - b)
    unit = f(tool_mass=1.0)
    cols.append(unit - b)
    for i in range(3):
        com = np.zeros(3)
        com[i] = 1.0
        cols.append(f(tool_mass=1.0, tool_com=com) - unit)
    return np.stack(cols, axis=1)


def _fit_tool(
    robot: Robot, cfg: SensorConfig, log: LogData, rows: np.ndarray, f_j: np.ndarray, part: str
) -> dict[str, Any]:
    """The tool (mass, centre of mass) or the tare that fits best, by least squares, the
    rest as configured."""
    free = list(range(6, 10)) if part == "tool" else list(range(6))
    fixed = [i for i in range(10) if i not in free]
    theta = np.concatenate([cfg.tare, [cfg.tool_mass], cfg.tool_mass * cfg.tool_com])
    A = [_affine(robot, cfg, log.q[k], log.wrench[k]) for k in rows]
    pairs = list(zip(rows, A, strict=True))
    y = np.concatenate([f_j[k] - a[:, 0] - a[:, 1:][:, fixed] @ theta[fixed] for k, a in pairs])
    M = np.concatenate([a[:, 1:][:, free] for a in A])
    theta[free] = np.linalg.lstsq(M, y, rcond=None)[0]
    d = [a[:, 0] + a[:, 1:] @ theta - f_j[k] for k, a in pairs]
    found: dict[str, Any] = {"misfit": float(np.sqrt(np.mean(np.sum(np.square(d), axis=1))))}
    if part == "tool":
        mass = float(theta[6])
        # the centre of mass shows only through moments: None when the task has none
        seen = np.linalg.norm(M[:, 1:], axis=0) > 1e-9
        com = theta[7:10] / mass if abs(mass) > 1e-9 and seen.all() else None
        found |= {"tool_mass": mass, "tool_com": None if com is None else com.tolist()}
    else:
        found["tare"] = theta[:6].tolist()
    return found


def _best_rotation(
    robot: Robot, cfg: SensorConfig, log: LogData, rows: np.ndarray, f_j: np.ndarray
) -> tuple[SensorConfig, dict[str, Any]] | None:
    """The rotation of the sensor frame that fits best (Kabsch on the forces), as a frame
    added to a copy of the model; None without the three forces in the task."""
    import pinocchio as pin

    if not {0, 1, 2} <= set(robot.rows) or cfg.frame == TASK_FRAME:
        return None
    idx = [list(robot.rows).index(r) for r in (0, 1, 2)]
    model = robot.model
    fid = frame_id(model, cfg.frame)
    data = model.createData()
    sign = -1.0 if cfg.reports == "wrench_on_sensor" else 1.0
    U, Y = [], []
    for k in rows:
        pin.framesForwardKinematics(model, data, log.q[k])
        R = data.oMf[fid].rotation
        hold = -cfg.tool_mass * (R.T @ model.gravity.linear)
        U.append(sign * (log.wrench[k][:3] - cfg.tare[:3]) - hold)  # in the true frame
        Y.append(R.T @ f_j[k][idx])  # the joints' force in the configured frame
    H = np.asarray(U).T @ np.asarray(Y)
    u, _, vt = np.linalg.svd(H)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(vt.T @ u.T))])
    dR = vt.T @ D @ u.T  # configured-frame coordinates of a true-frame vector
    new = model.copy()
    frame = new.frames[fid]
    placement = frame.placement * pin.SE3(dR, np.zeros(3))
    name = f"{cfg.frame}__fitted"
    new.addFrame(pin.Frame(name, frame.parentJoint, fid, placement, pin.FrameType.OP_FRAME))
    fitted_robot = Robot(new, robot.ee_frame, robot.task, robot.damping, robot.name)
    angle = float(np.degrees(np.linalg.norm(pin.log3(dR))))
    axis = pin.log3(dR)
    axis = (axis / np.linalg.norm(axis)).tolist() if angle > 1e-6 else [0.0, 0.0, 1.0]
    cfg_r = dataclasses.replace(cfg, frame=name)
    return cfg_r, {
        "robot": fitted_robot,
        "rotation": dR.tolist(),
        "angle_deg": angle,
        "axis": axis,
    }


def _velocity_scale(robot: Robot, log: LogData) -> float | None:
    """The logged velocity over the positions' differences (1 when in rad/s), or None
    when the arm hardly moved."""
    dq = np.stack([robot.difference(a, b) for a, b in zip(log.q[:-1], log.q[1:], strict=True)])
    rate = dq / np.diff(log.t)[:, None]
    v = 0.5 * (log.v[:-1] + log.v[1:])
    ok = np.all(np.isfinite(rate), axis=1) & np.all(np.isfinite(v), axis=1)
    rate, v = rate[ok], v[ok]
    if len(rate) == 0 or np.max(np.abs(rate)) < 1e-3:
        return None
    return float(np.sum(v * rate) / np.sum(rate * rate))


def check_setup(
    robot: Robot,
    observer: ObserverConfig,
    sensor: SensorConfig,
    log: LogData,
    momentum: MomentumConfig | None = None,
    torque: str = "total",
    alarm_time: float | None = None,
) -> dict[str, Any]:
    """The ``setup`` block of a diagnosis: the configured sensor against the joints, and
    the likely mistake if it does not hold. log: as read (its torque already total);
    torque: the log's declared convention, whose alternative is tried; alarm_time [s]: the
    first alarm of the diagnosis, if any: the samples after it are not read, unless it came
    within ``EARLY_ALARM`` of the start, which a setup mistake would cause (then the first
    ``EARLY_WINDOW`` is read). At most the first ``WINDOW`` of the log is read."""
    if momentum is None:
        momentum = parse_momentum(Section({}, "momentum_observer"), robot, observer.uncertainty)
    assert momentum is not None
    out: dict[str, Any] = {"ok": True, "likely_mistake": None, "message": "", "checks": {}}
    frames = sorted(set(log.frames) - {""})
    if frames:
        agrees = frames == [sensor.frame]
        out["frame_id"] = {"log": frames, "sensor.frame": sensor.frame, "agrees": agrees}
    scale = _velocity_scale(robot, log)
    out["velocity_scale"] = scale
    t0 = log.t[0] if len(log.t) else 0.0
    early = alarm_time is not None and alarm_time - t0 < EARLY_ALARM
    # an alarm this early is likely the mistake itself: the first second is read, and not
    # what may come later (a real fault); else up to the alarm, at most WINDOW
    end = t0 + WINDOW if alarm_time is None else min(alarm_time, t0 + WINDOW)
    if early:
        end = t0 + EARLY_WINDOW
    log = _head(log, int(np.searchsorted(log.t, end)))
    r = _residuals(robot, observer, momentum, log, log.tau)
    slow = np.all(np.abs(log.v) < SLOW, axis=1) & np.all(np.isfinite(r), axis=1)
    # a reading the observers would skip as implausible is no evidence either
    slow &= np.all(np.abs(log.wrench) <= observer.stream.max_force, axis=1)
    # the first five time constants: the filter starts from zero
    period = float(np.median(np.diff(log.t))) if len(log.t) > 1 else 1.0e-3
    slow[: max(1, round(5.0 / (momentum.gain * period)))] = False
    rows = np.flatnonzero(slow)
    if len(rows) > MAX_SAMPLES:
        rows = rows[np.linspace(0, len(rows) - 1, MAX_SAMPLES).astype(int)]
    f_j, res = _joint_forces(robot, momentum, log, r, rows)
    out["window"] = [float(t0), float(log.t[-1]) if len(log.t) else float(t0)]
    out["samples"] = len(rows)
    if scale is not None and not 0.8 < scale < 1.25:
        unit = min(
            UNIT_SCALES, key=lambda u: abs(math.log(abs(scale) / UNIT_SCALES[u]) if scale else 1e9)
        )
        out |= {"ok": False, "likely_mistake": "velocity_units"}
        out["message"] = (
            f"the velocities are {scale:.3g} times the positions' rate of change: logged in "
            f"{unit}, expected rad/s"
        )
        return out
    if len(rows) < 10:
        out["message"] = f"{len(rows)} slow samples (|v| < {SLOW} rad/s): nothing checked"
        return out
    model = SensorModel(robot, sensor)
    res_torque, res_mass = (float(x) for x in np.median(res, axis=0))
    configured = _misfit(model, log, rows, f_j)
    checks: dict[str, dict[str, Any]] = {}
    flip = "wrench_by_arm" if sensor.reports == "wrench_on_sensor" else "wrench_on_sensor"
    if sensor.frame != TASK_FRAME:
        alt = dataclasses.replace(sensor, reports=flip)
        misfit = _misfit(SensorModel(robot, alt), log, rows, f_j)
        checks["reports"] = {"misfit": misfit, "value": flip}
        rot = _best_rotation(robot, sensor, log, rows, f_j)
        if rot is not None:
            cfg_r, found = rot
            fitted_robot = found.pop("robot")
            checks["frame"] = {
                "misfit": _misfit(SensorModel(fitted_robot, cfg_r), log, rows, f_j),
                **found,
            }
        for part in ("tool", "tare"):
            checks[part] = _fit_tool(robot, sensor, log, rows, f_j, part)
    else:  # already task forces: only the sign can be wrong
        flipped = log._replace(wrench=-log.wrench)
        checks["reports"] = {"misfit": _misfit(model, flipped, rows, f_j), "value": "negated"}
    other = "without_gravity" if torque == "total" else "total"
    g = np.stack([robot.gravity(q) for q in log.q])
    tau_alt = log.tau + g if torque == "total" else log.tau - g
    f_alt, _ = _joint_forces(
        robot, momentum, log, _residuals(robot, observer, momentum, log, tau_alt), rows
    )
    checks["torque"] = {"misfit": _misfit(model, log, rows, f_alt), "value": other}
    out["checks"] = checks
    out |= {"misfit": configured, "resolution": res_torque, "mass_resolution": res_mass}
    vary = _postures_vary(robot, sensor, log, rows)
    out["postures_vary"] = vary
    # at one posture the model's whole error (the friction held at rest too) is one
    # constant, which a fitted offset absorbs; across postures only the mass error's part
    offset_floor = res_mass if vary else res_mass + res_torque
    name = _likely(checks, configured, res_torque, offset_floor)
    if name is None and configured <= 2.0 * (res_torque + res_mass):
        out["message"] = (
            f"the reading agrees with the joints: misfit {configured:.2f} N, within what "
            f"they resolve ({res_torque:.2f} N, {res_mass:.2f} N more from the mass error)"
        )
        return out
    if name is None:
        out["ok"] = False
        out["message"] = (
            f"the reading disagrees with the joints (misfit {configured:.2f} N, they resolve "
            f"{res_torque + res_mass:.2f} N), and no single mistake explains it"
        )
        return out
    if name in ("tool", "tare") and not out["postures_vary"]:
        name = "tool_or_tare"  # at one posture a tool's weight and a tare are one offset
    out |= {"ok": False, "likely_mistake": name}
    out["message"] = _explain(name, checks, configured, sensor, torque)
    return out


def _likely(
    checks: dict[str, dict[str, Any]], configured: float, res_torque: float, offset_floor: float
) -> str | None:
    """The alternative that explains the misfit, or None. A discrete one (the sign, the
    torque convention) or a rotation must halve the misfit by more than the joints resolve
    (the torque bound through (J^T)^+); a fitted offset (the tool, the tare), which also
    absorbs the model's own constant error, by more than offset_floor."""
    gains = {}
    for name, found in checks.items():
        gain = configured - found["misfit"]
        if name == "frame" and found["angle_deg"] < 5.0:
            continue
        floor = offset_floor if name in ("tool", "tare") else res_torque
        if found["misfit"] < BETTER * configured and gain > floor:
            gains[name] = gain
    # a discrete or rotated explanation first: the offsets fit part of any mistake
    for group in (("reports", "torque", "frame"), ("tool", "tare")):
        found = {k: v for k, v in gains.items() if k in group}
        if found:
            return max(found, key=lambda k: found[k])
    return None


def _postures_vary(robot: Robot, sensor: SensorConfig, log: LogData, rows: np.ndarray) -> bool:
    """Gravity turned by more than 0.1 rad in the sensor frame over the samples read: only
    then are a tool's weight and a tare told apart."""
    import pinocchio as pin

    if sensor.frame == TASK_FRAME:
        return False
    model, data = robot.model, robot.model.createData()
    fid = model.getFrameId(sensor.frame)
    g = []
    for k in rows:
        pin.framesForwardKinematics(model, data, log.q[k])
        g.append(data.oMf[fid].rotation.T @ model.gravity.linear)
    G = np.asarray(g) / max(np.linalg.norm(model.gravity.linear), 1e-12)
    return bool(np.max(np.linalg.norm(G - G.mean(axis=0), axis=1)) > 0.1)


def _explain(
    name: str,
    checks: dict[str, dict[str, Any]],
    configured: float,
    sensor: SensorConfig,
    torque: str,
) -> str:
    found = checks["tare" if name == "tool_or_tare" else name]
    fit = f"misfit {found['misfit']:.2f} N against {configured:.2f} N as configured"
    if name == "reports":
        return (
            f"sensor.reports: the reading fits the joints with the opposite sign ({fit}); "
            f"expected {found['value']}?"
        )
    if name == "frame":
        axis = ", ".join(f"{a:.2f}" for a in found["axis"])
        return (
            f"sensor.frame: the reading fits the joints in {sensor.frame!r} turned "
            f"{found['angle_deg']:.1f} deg about [{axis}] ({fit})"
        )
    if name == "torque":
        return (
            f"log.torque: the joints fit the reading with the torque {found['value']} "
            f"({fit}); configured {torque}"
        )
    tool = checks["tool"]
    at = (
        ""
        if tool["tool_com"] is None
        else " at [{}] m".format(", ".join(f"{c:.3f}" for c in tool["tool_com"]))
    )
    tool_text = (
        f"a tool of {tool['tool_mass']:.3f} kg{at} (configured {sensor.tool_mass} kg; "
        f"misfit {tool['misfit']:.2f} N)"
    )
    tare = ", ".join(f"{c:.2f}" for c in checks["tare"]["tare"])
    tare_text = f"a tare of [{tare}] (misfit {checks['tare']['misfit']:.2f} N)"
    as_is = f"{configured:.2f} N as configured"
    if name == "tool":
        return f"sensor.tool: the reading fits the joints with {tool_text}; {as_is}"
    if name == "tare":
        return f"sensor.tare: the reading fits the joints with {tare_text}; {as_is}"
    return (
        f"sensor.tool or sensor.tare: an offset of the reading ({configured:.2f} N as "
        f"configured) fits {tool_text} or {tare_text}; the log holds one posture, which "
        "cannot tell them apart"
    )
