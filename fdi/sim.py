"""The paper's experiment (Section 5): one closed-loop run per scenario.

Scenarios: 'healthy' (no fault), 'fault' (the sensor fault, no accommodation) and
'accommodated' (the fault, with w subtracted from the measured force, Section 4.3). The
observer runs in all three. Each control period: the nominal model terms are computed once
at the measured state; the observer takes that state with the torque and force of the
period that just ended; the controller computes the torque; the plant integrates.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.signal import cont2discrete, lfilter

from .config import Config
from .controller import ImpedanceController, ImpedanceFilter
from .errors import FdiError
from .faults import SensorFault
from .interaction import Interaction
from .observer import FaultObserver
from .plant import Plant
from .robot import Robot
from .trajectory import Trajectory

__all__ = ["SCENARIOS", "RunResult", "SimulationError", "simulate", "simulate_all", "summarize"]

SCENARIOS = ("healthy", "fault", "accommodated")


class SimulationError(FdiError, RuntimeError):
    """The closed loop produced a non-finite state."""


@dataclass
class RunResult:
    """One scenario. series: time series by name, first axis time; summary: metrics;
    completed: False when the run was interrupted (the series then end early)."""

    name: str
    series: dict[str, np.ndarray]
    summary: dict[str, Any] = field(default_factory=dict)
    completed: bool = True


def _buffers(steps: int, robot: Robot) -> dict[str, np.ndarray]:
    n, m, nq = robot.nv, robot.m, robot.nq
    shapes = {
        "t": (),
        "q": (nq,),
        "v": (n,),
        "tau": (n,),
        "p": (m,),
        "p_d": (m,),
        "f_true": (m,),
        "f_measured": (m,),
        "fault_true": (m,),
        "w": (m,),
        "residual": (),
        "threshold": (),
        "dead_zone": (),
        "xi": (m,),
        "xi_true": (m,),
        "task_error": (m,),
    }
    out = {k: np.full((steps, *s), np.nan) for k, s in shapes.items()}
    for k in ("alarm", "exceed", "adapting", "singular", "accommodating"):
        out[k] = np.zeros(steps, dtype=bool)
    return out


def _samples(cfg: Config) -> int:
    """Samples of a run: t = 0, dt, ..., horizon."""
    return round(cfg.simulation.horizon / cfg.simulation.dt) + 1


class _Run:
    """One scenario's closed loop, advanced sample by sample. ``fork`` copies its state, so
    runs that agree up to a sample can share the work up to it (``simulate_all``)."""

    def __init__(self, cfg: Config, scenario: str, ideal: bool, robot: Robot) -> None:
        if scenario not in SCENARIOS:
            raise FdiError(f"scenario: got {scenario!r}, expected one of {', '.join(SCENARIOS)}")
        self.cfg, self.robot, self.scenario = cfg, robot, scenario
        sim = cfg.simulation
        self.dt = sim.dt
        self.steps = _samples(cfg)
        self.rng = np.random.default_rng(sim.seed)
        self.plant = Plant(robot, cfg.plant, ideal=ideal)
        self.noise_std = np.zeros(robot.m) if ideal else np.asarray(cfg.plant.force_noise_std)
        self.q, self.v = sim.q0.copy(), sim.v0.copy()
        p0 = robot.ee_position(self.q)
        self.traj = Trajectory(cfg.trajectory, p0, robot.ee_rotation(self.q), robot.rotations)
        self.human = Interaction(cfg.interaction, p0)
        self.fault = SensorFault(cfg.fault, self.rng, self.dt)
        self.ctrl = ImpedanceController(robot, cfg.controller, self.dt, posture=sim.q0)
        obs_cfg = cfg.observer
        if ideal:
            zero_n, zero_m = np.zeros(robot.nv), np.zeros(robot.m)
            obs_cfg = replace(obs_cfg, torque_bound=zero_n, force_bound=zero_m, mass_error=0.0)
        self.observer = FaultObserver(robot, obs_cfg, self.dt)
        self.rec = _buffers(self.steps, robot)
        self.rec["f_sensor"] = np.full_like(self.rec["f_true"], np.nan)  # for fault_true
        self.prev_tau: np.ndarray | None = None
        self.prev_f: np.ndarray | None = None
        self.k = 0  # the next sample
        self.wall = 0.0  # [s] spent on this run's samples, shared ones included

    def fork(self, scenario: str) -> _Run:
        """A copy that continues as ``scenario``, with its own state and random stream."""
        new = copy.copy(self)
        new.scenario = scenario
        new.rec = {k: a.copy() for k, a in self.rec.items()}
        new.rng = copy.deepcopy(self.rng)
        new.fault = SensorFault(self.cfg.fault, new.rng, self.dt)
        new.observer = self.observer.copy()
        new.ctrl = self.ctrl.copy()
        return new

    def advance(self, k_end: int) -> bool:
        """Run samples k .. k_end - 1; False when a KeyboardInterrupt stopped it."""
        cfg, robot, dt, steps = self.cfg, self.robot, self.dt, self.steps
        faulty = self.scenario != "healthy"
        accommodate = self.scenario == "accommodated"
        always = cfg.accommodation.activation == "always"
        correct_ff = cfg.accommodation.correct_feedforward
        observer, ctrl, traj, human, plant, fault = (
            self.observer,
            self.ctrl,
            self.traj,
            self.human,
            self.plant,
            self.fault,
        )
        rng, noise_std, m = self.rng, self.noise_std, robot.m
        noisy = bool(noise_std.any())
        state_force = human.depends_on_state
        # the recording arrays, bound once: a dict lookup per sample and series adds up
        rec = self.rec
        r_t, r_q, r_v, r_tau, r_p, r_pd = (rec[k] for k in ("t", "q", "v", "tau", "p", "p_d"))
        r_ft, r_fm, r_fs, r_w = (rec[k] for k in ("f_true", "f_measured", "f_sensor", "w"))
        r_res, r_thr, r_dz, r_xi, r_err = (
            rec[k] for k in ("residual", "threshold", "dead_zone", "xi", "task_error")
        )
        r_alarm, r_adapt, r_sing, r_acc = (
            rec[k] for k in ("alarm", "adapting", "singular", "accommodating")
        )
        q, v, prev_tau, prev_f = self.q, self.v, self.prev_tau, self.prev_f
        k = self.k
        start = time.perf_counter()
        completed = True
        # a diverging state overflows in the finiteness check below, which is its purpose
        with np.errstate(over="ignore", invalid="ignore"):
            try:
                while k < k_end:
                    t = k * dt
                    T = robot.terms(q, v)
                    est = observer.update(q, v, prev_tau, prev_f, T)
                    ref = traj(t)
                    f_true = human(t, T.p, T.J @ v if state_force else T.p)
                    f_sensor = f_true + noise_std * rng.standard_normal(m) if noisy else f_true
                    f_meas = fault(t, f_sensor) if faulty else f_sensor
                    on = accommodate and (always or est.alarm)
                    f_corr = f_meas - est.w if on else f_meas
                    out = ctrl.step(q, v, T, ref, f_corr, f_corr if correct_ff else f_meas)

                    r_t[k], r_q[k], r_v[k], r_tau[k] = t, q, v, out.tau
                    r_p[k], r_pd[k], r_ft[k], r_fm[k] = T.p, ref.p, f_true, f_meas
                    r_fs[k], r_w[k], r_res[k] = f_sensor, est.w, est.residual
                    r_thr[k], r_dz[k] = est.threshold, est.dead_zone
                    r_alarm[k], r_adapt[k] = est.alarm, est.adapting
                    r_xi[k], r_err[k], r_sing[k], r_acc[k] = out.xi, out.error, out.singular, on
                    k += 1
                    if k == steps:
                        break
                    q, v = plant.step(t, q, v, out.tau, dt, human)
                    if not math.isfinite(q @ q + v @ v):  # NaN and inf propagate
                        raise SimulationError(
                            f"{self.scenario}: the state became non-finite at t = {t + dt:.4f} s "
                            f"(|tau| max {np.abs(out.tau).max():.3g} N m); lower the gains or dt"
                        )
                    prev_tau, prev_f = out.tau, f_meas
            except KeyboardInterrupt:
                completed = False
        self.wall += time.perf_counter() - start
        self.q, self.v, self.prev_tau, self.prev_f, self.k = q, v, prev_tau, prev_f, k
        return completed

    def result(self) -> RunResult:
        """The recorded series and the summary, with the diagnostics the loop does not need:
        the impedance error against the TRUE force (its own filter, fed f_true), the fault
        actually added to the reading, and where the residual exceeded its threshold."""
        cfg, rec, done = self.cfg, self.rec, self.k
        c = cfg.controller
        true_filter = ImpedanceFilter(c.Md, c.Bd, c.Kd, self.dt)
        rec["fault_true"][:done] = rec["f_measured"][:done] - rec["f_sensor"][:done]
        rec["xi_true"][:done] = rec["task_error"][:done] - _filtered(
            true_filter, rec["f_true"][:done]
        )
        rec["exceed"][:done] = rec["residual"][:done] > rec["threshold"][:done]
        series = {k: a[:done] for k, a in rec.items() if k != "f_sensor"}
        result = RunResult(self.scenario, series, completed=done == self.steps)
        obs = self.observer
        result.summary = summarize(
            cfg, self.scenario, series, self.wall, self.robot, obs.detection_time, obs.isolated
        )
        result.summary["completed"] = result.completed
        return result


def simulate(
    cfg: Config,
    scenario: str,
    *,
    ideal: bool = False,
    robot: Robot | None = None,
) -> RunResult:
    """Run one scenario of ``cfg``; ``ideal`` makes the plant the nominal model, noise-free,
    and tells the observer so (its declared uncertainty becomes zero): the textbook case.

    A KeyboardInterrupt ends the run early and returns what was recorded, with
    ``completed=False``.
    """
    run = _Run(cfg, scenario, ideal, robot or cfg.robot.build())
    run.advance(run.steps)
    return run.result()


def simulate_all(
    cfg: Config,
    scenarios: Sequence[str] = SCENARIOS,
    *,
    ideal: bool = False,
    robot: Robot | None = None,
) -> Iterator[RunResult]:
    """Run several scenarios, yielding each result as it finishes, in the order given.

    Before the fault's onset the three scenarios are the same closed loop: no fault, and
    accommodation waits for a detection. So when accommodation is 'after_detection', the
    samples before the onset are simulated once and the runs fork there, unless an alarm
    latched before the onset (a false alarm would switch accommodation on early). The
    results are those of separate runs (``tests/test_sim.py`` compares them exactly).
    """
    robot = robot or cfg.robot.build()
    names = list(scenarios)
    dt = cfg.simulation.dt
    onset = math.ceil(cfg.fault.onset / dt - 1e-9)  # the first faulty sample
    steps = _samples(cfg)
    forks: dict[str, _Run] = {}
    if len(names) > 1 and cfg.accommodation.activation == "after_detection" and 0 < onset < steps:
        base = _Run(cfg, "healthy", ideal, robot)  # identical to every scenario until onset
        if not base.advance(onset):
            base.scenario = names[0]
            yield base.result()
            return
        if not base.observer.alarm:
            forks = {name: base.fork(name) for name in names}
    for name in names:
        run = forks.get(name) or _Run(cfg, name, ideal, robot)
        completed = run.advance(run.steps)
        yield run.result()
        if not completed:
            return


def _filtered(flt: ImpedanceFilter, f: np.ndarray) -> np.ndarray:
    """p_f (N, m) of the impedance filter driven by the force series f (N, m), from rest.

    With diagonal Md, Bd, Kd (the usual case) the axes are independent second-order systems
    and each runs through lfilter, with the same zero-order-hold discretisation as the
    filter's state (one sample of delay: p_f[k] does not see f[k]); otherwise the state
    recursion itself.
    """
    m = flt.m
    out = np.empty_like(f)
    mats = (flt.Md, flt.Bd, flt.Kd)
    if all(np.count_nonzero(M - np.diag(np.diag(M))) == 0 for M in mats):
        for i in range(m):
            md, bd, kd = (float(M[i, i]) for M in mats)
            b, a, _ = cont2discrete(([1.0], [md, bd, kd]), flt.dt, method="zoh")
            out[:, i] = lfilter(np.ravel(b), a, f[:, i])
        return out
    flt.reset()
    for k in range(len(f)):
        out[k] = flt.p
        flt.step(f[k])
    return out


def _axis_names(robot: Robot) -> list[str]:
    return [("x", "y", "z", "rx", "ry", "rz")[r] for r in robot.rows]


def summarize(
    cfg: Config,
    scenario: str,
    s: dict[str, np.ndarray],
    wall: float,
    robot: Robot,
    detection_time: float | None,
    isolated: np.ndarray,
) -> dict[str, Any]:
    """The metrics of summary.json for one run (see docs/paper.md for each definition)."""
    t = s["t"]
    faulty = scenario != "healthy"
    onset = cfg.fault.onset
    before = t < onset if faulty else np.ones_like(t, dtype=bool)
    after = t >= onset
    armed = t >= cfg.observer.detection_start
    exceed = s["exceed"] & armed
    rising = exceed & ~np.concatenate(([False], exceed[:-1]))
    xi_norm = np.linalg.norm(s["xi_true"], axis=1) if len(t) else np.zeros(0)
    w_norm = np.linalg.norm(s["w"], axis=1) if len(t) else np.zeros(0)
    detected = detection_time is not None and (not faulty or detection_time >= onset)
    names = _axis_names(robot)
    final = {}
    if len(t):
        fault_final = s["fault_true"][-1]
        w_final = s["w"][-1]
        final = {
            "fault_true_final": fault_final.tolist(),
            "fault_estimate_final": w_final.tolist(),
            "identification_error_final": float(np.linalg.norm(fault_final - w_final)),
            "impedance_error_final": float(xi_norm[-1]),
        }
    settle = None
    if faulty and len(t) and cfg.fault.kind == "bias":
        err = np.abs(s["w"] - s["fault_true"]) <= 0.02 * np.abs(cfg.fault.value)
        ok = np.all(err, axis=1) & after
        bad = np.flatnonzero(~ok & after)
        if ok[-1]:
            settle = float(t[bad[-1] + 1]) if bad.size else float(t[after][0])
    ratio = s["residual"][before] / np.maximum(s["threshold"][before], 1e-300)
    return {
        "fault_onset": onset if faulty else None,
        "fault_kind": cfg.fault.kind if faulty else None,
        "detected": bool(detected and faulty),
        "detection_time": detection_time if faulty and detected else None,
        "detection_delay": (detection_time - onset) if faulty and detected else None,
        "false_alarms": int(np.count_nonzero(rising & before)),
        "isolated_axes": [names[i] for i in range(robot.m) if isolated[i]],
        **final,
        "identification_settling_time": settle,
        "max_estimate_norm_before_fault": float(w_norm[before].max()) if before.any() else 0.0,
        "max_residual_over_threshold_before_fault": float(ratio.max()) if ratio.size else 0.0,
        "impedance_error_rms_after_fault": float(np.sqrt(np.mean(xi_norm[after] ** 2)))
        if after.any()
        else None,
        "impedance_error_max": float(xi_norm.max()) if len(t) else None,
        "singular_steps": int(np.count_nonzero(s["singular"])),
        "max_abs_torque": np.abs(s["tau"]).max(axis=0).tolist() if len(t) else None,
        "wall_time_s": wall,
        "realtime_factor": float(t[-1] / wall) if len(t) and wall > 0 else None,
    }
