"""The streaming diagnosis's latency, as a real 1 kHz loop sees it, on the paper's arm and
Panda: p50, p99, p99.9 and max over --calls calls, and the memory each call allocates
(tracemalloc), side by side in one run, of

- the whole pipeline, ``Diagnoser.update`` and ``step`` (the sensor's conversion, the
  momentum observer, the PI observer and the accommodation in one compiled call), with the
  reading in the task axes and, on Panda, the raw 6-D reading of a sensor at the hand;
- each part alone: ``FaultObserver.update`` and ``step``, ``ContactObserver.update``,
  ``SensorModel.to_task``;
- the hand-written closed-form observer of the paper's arm called the same way (floor.py's
  ``stream_update``: the floor of a Python loop calling compiled code once per sample).

The samples are those of a simulated fault run of each arm (the shipped config, its fault
at 2 s), replayed with their own timestamps. Run from benchmarks/:

    python latency.py [--calls 100000] [--passes 3] [--out ../docs/figures/latency.json]
"""

from __future__ import annotations

import argparse
import gc
import json
import time
import tracemalloc
from pathlib import Path
from typing import NamedTuple

import numpy as np
from floor import new_stream_state, stream_update

import fdi
from fdi.core.jit import entry_point
from fdi.model.sensor import SensorConfig, SensorModel

ROOT = Path(__file__).resolve().parents[1]


# a sensor at Panda's hand flange with a tool and a tare, reporting as most sensors do
HAND = SensorConfig(
    frame="panda_hand",
    reports="wrench_on_sensor",
    tool_mass=0.7,
    tool_com=np.array([0.01, -0.02, 0.06]),
    tare=np.array([1.5, -0.5, 2.0, 0.05, -0.02, 0.01]),
)


class Samples(NamedTuple):
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    wrench: np.ndarray  # (N, columns): the reading each contender takes


def samples(config: str, calls: int) -> tuple[fdi.Robot, fdi.Config, Samples]:
    horizon = calls / 1000.0 + 0.001
    cfg = fdi.load_config(ROOT / "configs" / f"{config}.yaml", [f"simulation.horizon={horizon}"])
    s = fdi.simulate(cfg, "fault").series
    return (
        cfg.robot.build(),
        cfg,
        Samples(s["t"], s["q"], s["v_measured"], s["tau"], s["f_measured"]),
    )


def raw_readings(robot: fdi.Robot, cfg: SensorConfig, log: Samples) -> Samples:
    """The same samples as a sensor at ``cfg.frame`` reads them (6-D, in its frame and sign,
    with the tool's weight and the tare): ``SensorModel.to_reading``."""
    model = SensorModel(robot, cfg)
    out = np.stack([model.to_reading(q, f) for q, f in zip(log.q, log.wrench, strict=True)])
    return log._replace(wrench=out)


def timed(call, log: Samples, calls: int) -> np.ndarray:
    """Nanoseconds of each call, the garbage collector off as a real loop would have it."""
    ns = np.empty(calls)
    t, q, v, tau, f = log.t, log.q, log.v, log.tau, log.wrench
    clock = time.perf_counter_ns
    gc.disable()
    try:
        call(float(t[0]), q[0], v[0], None, f[0])
        for k in range(1, calls):
            t0 = clock()
            call(float(t[k]), q[k], v[k], tau[k - 1], f[k])
            ns[k] = clock() - t0
    finally:
        gc.enable()
    return ns[1:]


def allocations(call, log: Samples, start: int, count: int) -> tuple[float, float]:
    """(bytes still held after the calls, per call; the largest transient bytes of one call)
    measured with tracemalloc (which slows the calls: not timed)."""
    t, q, v, tau, f = log.t, log.q, log.v, log.tau, log.wrench
    args = [
        (float(t[k]), q[k], v[k], tau[k - 1] if k else None, f[k])
        for k in range(start, start + count)
    ]
    tracemalloc.start()
    call(*args[0])
    base, _ = tracemalloc.get_traced_memory()
    peak = 0
    for a in args[1:]:
        tracemalloc.reset_peak()
        before, _ = tracemalloc.get_traced_memory()
        call(*a)
        _, p = tracemalloc.get_traced_memory()
        peak = max(peak, p - before)
    held, _ = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return (held - base) / (count - 1), float(peak)


def floor_call(cfg: fdi.Config):
    o = cfg.observer
    st, coef = new_stream_state(), np.zeros((5, 4))
    lam, gamma = np.array(o.Lambda), np.diag(o.Gamma).copy()
    tau_bar = np.array(o.uncertainty.torque_bound)
    f_rate, margin = float(o.uncertainty.force_rate[0]), float(o.detection.margin)
    zero = np.zeros(2)
    # called like fdi's observer calls its kernel: through the entry point, no dispatch
    ep = entry_point(
        stream_update, 0.0, zero, zero, zero, zero, st, coef, lam, gamma, tau_bar, f_rate, margin
    )

    def call(t, q, v, tau, f):
        return ep(
            t, q, v, zero if tau is None else tau, f, st, coef, lam, gamma, tau_bar, f_rate, margin
        )

    return call, st


def stats(ns: np.ndarray) -> dict[str, float]:
    p50, p99, p999 = np.percentile(ns, [50, 99, 99.9])
    return {
        "p50_us": p50 / 1e3,
        "p99_us": p99 / 1e3,
        "p99.9_us": p999 / 1e3,
        "max_us": ns.max() / 1e3,
    }


def contenders(robot: fdi.Robot, cfg: fdi.Config, arm: str) -> dict[str, tuple[object, bool]]:
    """name -> (a function making a fresh callable, whether it takes the raw 6-D reading)."""

    def diagnoser(sensor: SensorConfig | None) -> fdi.Diagnoser:
        return fdi.Diagnoser(
            robot, cfg.observer, sensor, cfg.momentum, cfg.accommodation, cfg.simulation.dt
        )

    def contact() -> fdi.ContactObserver:
        return fdi.ContactObserver(robot, cfg.momentum, cfg.simulation.dt, cfg.observer.stream)

    def to_task():
        model = SensorModel(robot, HAND)
        return lambda t, q, v, tau, f: model.to_task(q, f)

    out: dict[str, tuple[object, bool]] = {
        "Diagnoser.update": (lambda: diagnoser(None).update, False),
        "Diagnoser.step": (lambda: diagnoser(None).step, False),
    }
    if arm == "panda":
        out["Diagnoser.step, raw 6-D"] = (lambda: diagnoser(HAND).step, True)
        out["SensorModel.to_task"] = (to_task, True)
    out |= {
        "ContactObserver.update": (lambda: contact().update, False),
        "FaultObserver.update": (lambda: fdi.FaultObserver(robot, cfg.observer).update, False),
        "FaultObserver.step": (lambda: fdi.FaultObserver(robot, cfg.observer).step, False),
    }
    if arm == "reyes_kelly":
        out["closed-form floor"] = (lambda: floor_call(cfg)[0], False)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=100_000)
    ap.add_argument("--passes", type=int, default=3, help="each contender in turn, this often")
    ap.add_argument("--out", type=Path, default=None, help="write the table as JSON here")
    args = ap.parse_args()
    rows: dict[str, dict[str, float]] = {}
    for arm in ("reyes_kelly", "panda"):
        robot, cfg, log = samples(arm, args.calls)
        raw = raw_readings(robot, HAND, log) if arm == "panda" else log
        makers = contenders(robot, cfg, arm)
        # in one run, taken in turn --passes times: the best pass per contender
        best: dict[str, dict[str, float]] = {}
        for _ in range(args.passes):
            for name, (make, takes_raw) in makers.items():
                s = stats(timed(make(), raw if takes_raw else log, args.calls))
                if name not in best or s["p50_us"] < best[name]["p50_us"]:
                    best[name] = s
        for name, (make, takes_raw) in makers.items():
            held, peak = allocations(make(), raw if takes_raw else log, 0, 2000)
            best[name].update({"held_bytes_per_call": held, "peak_bytes_per_call": peak})
            rows[f"{arm} {name}"] = best[name]
        if arm == "reyes_kelly":
            # the floor is the same observer: its estimate at the end is fdi's
            call, st = floor_call(cfg)
            obs = fdi.FaultObserver(robot, cfg.observer)
            for k in range(args.calls):
                tau = log.tau[k - 1] if k else None
                call(float(log.t[k]), log.q[k], log.v[k], tau, log.wrench[k])
                obs.update(log.t[k], log.q[k], log.v[k], tau, log.wrench[k])
            rows[f"{arm} closed-form floor"]["w_difference_N"] = float(
                np.abs(st[40:42] - obs.w).max()
            )
    head = f"{'call':<38} {'p50':>7} {'p99':>7} {'p99.9':>7} {'max':>8}"
    print(head + f"  {'held B':>7} {'peak B':>7}   [us per call; bytes per call]")
    for name, r in rows.items():
        print(
            f"{name:<38} {r['p50_us']:7.2f} {r['p99_us']:7.2f} {r['p99.9_us']:7.2f} "
            f"{r['max_us']:8.1f}  {r['held_bytes_per_call']:7.1f} {r['peak_bytes_per_call']:7.0f}"
        )
    floor = rows["reyes_kelly closed-form floor"]["p50_us"]
    print()
    for name in ("FaultObserver.update", "Diagnoser.step"):
        rk = rows[f"reyes_kelly {name}"]["p50_us"] / floor
        print(f"reyes_kelly: {name} p50 is {rk:.1f} x the closed-form floor's, in the same run")
    print(
        f"closed-form floor against fdi, |w| difference at the end: "
        f"{rows['reyes_kelly closed-form floor']['w_difference_N']:.2e} N"
    )
    if args.out:
        args.out.write_text(json.dumps({"calls": args.calls, "rows": rows}, indent=2) + "\n")


if __name__ == "__main__":
    main()
