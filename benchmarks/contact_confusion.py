"""Sensor fault or contact: the confusion matrix of the diagnosis (docs/contact.md).

For each arm (the paper's arm, Panda, UR5, Kinova), at its shipped posture and at two
postures drawn around it, seeded runs of these truths, the event at 1 s, 0.8 s after it,
each arm's shipped config (the momentum observer on, as shipped):

- none: no fault, no contact, the person's force drawn in a 40 N cube;
- bias: a step bias of 1, 2 or 4 times the minimum detectable bias of its random
  direction (``fdi.minimum_detectable_bias``, the PI observer's, at that posture);
- drift: a bias of 20 N along a random direction, reached over 0.5 s;
- contact: a push of 15, 30 or 60 N in a random direction on a random link of the chain
  (the sensor's own link included), at a random point 3 to 8 cm from the link's origin,
  for 0.4 s (so that the run also shows what is left once it ends);
- near_wrist: 30 N on the sensor's own link and on the link before it, along each of the
  six world axes;
- impact: 100 N at the tool, which the sensor measures, for 20 ms;
- moving_step: the person's force steps by 60 N in a random direction while the arm
  tracks a sine;
- contact_bias: a 30 N push on a random link from 0.6 s, and a bias of twice the
  minimum detectable one from 1 s.

Printed per arm: the matrix of truth against the first diagnosis held, and against any
``sensor_fault`` held at any time; the delay of each diagnosis (median, max); the contact
link found (exact, within one link); what the PI observer learned from contacts that
ended; and the goals of issue 22.

    python contact_confusion.py [--arms reyes_kelly panda ur5 kinova] [--per 4] [--seed 0]
        [--plant mujoco] [--set plant.coulomb.law=tanh]

``--plant mujoco``: MuJoCo integrates the arm and its F/T sensor reads the force
(``plant.engine: mujoco``, the ``mujoco`` extra); ``--set KEY=VALUE`` overrides every
config (``--set plant.coulomb.law=tanh``: MuJoCo with fdi's friction law).
"""

from __future__ import annotations

import argparse
import time
from collections import Counter
from pathlib import Path

import numpy as np

import fdi
from fdi.config.experiment import load_config
from fdi.io.yaml import read_mapping_file as read_config
from fdi.observers.momentum_params import DIAGNOSES, contact_candidates, link_name

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
ONSET, AFTER = 1.0, 0.8  # [s]
CONTACT_FOR = 0.4  # [s] how long a contact lasts
TRUTHS = (
    "none",
    "bias",
    "drift",
    "contact",
    "near_wrist",
    "impact",
    "moving_step",
    "contact_bias",
)
# the diagnoses that are right for each truth (the first one held)
RIGHT = {
    "none": {"none"},
    "bias": {"sensor_fault"},
    "drift": {"ambiguous", "sensor_fault"},
    "contact": {"contact", "ambiguous", "none"},
    "near_wrist": {"contact", "ambiguous", "none"},
    "impact": {"none", "ambiguous", "contact"},
    "moving_step": {"none"},
    "contact_bias": {"contact", "ambiguous"},
}
HARM = ("contact", "near_wrist", "impact", "moving_step", "contact_bias")


def _unit(rng: np.random.Generator, d: int) -> np.ndarray:
    u = rng.normal(size=d)
    return u / np.linalg.norm(u)


def _yaml(x: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:.4f}" for v in x) + "]"


def _push(link: str, point: np.ndarray, force: np.ndarray, onset: float) -> str:
    return (
        f"contact={{link: {link}, point: {_yaml(point)}, force: {_yaml(force)}, "
        f"onset: {onset}, duration: {CONTACT_FOR}}}"
    )


def _postures(arm: str, rng: np.random.Generator, robot: fdi.Robot) -> list[np.ndarray]:
    model = robot.model
    lo, hi = np.full(robot.nv, -np.inf), np.full(robot.nv, np.inf)
    for j in range(1, model.njoints):  # per angle: continuous joints have no limits
        if model.nqs[j] == 1:
            lo[model.idx_vs[j]] = model.lowerPositionLimit[model.idx_qs[j]]
            hi[model.idx_vs[j]] = model.upperPositionLimit[model.idx_qs[j]]
    q0 = np.array(read_config(CONFIGS / f"{arm}.yaml")["initial"]["q"], dtype=float)
    out = [q0]
    for _ in range(2):  # around the shipped one, inside the limits with 10 % margin
        span = np.where(np.isfinite(hi - lo), hi - lo, 0.0)
        q = q0 + rng.uniform(-0.35, 0.35, size=q0.shape)
        out.append(
            np.clip(
                q,
                np.where(np.isfinite(lo), lo + 0.1 * span, -np.inf),
                np.where(np.isfinite(hi), hi - 0.1 * span, np.inf),
            )
        )
    return out


def draws(arm: str, per: int, seed: int) -> list[tuple[str, int, str, list[str], dict]]:
    """(truth, posture index, scenario, overrides, what was drawn) for every run."""
    base = load_config(CONFIGS / f"{arm}.yaml")
    robot = base.robot.build()
    links = [link_name(robot, int(j)) for j in contact_candidates(robot)]
    rng = np.random.default_rng(seed)
    m = base.m
    common = [f"simulation.horizon={ONSET + AFTER}", f"fault.onset={ONSET}"]
    out = []
    for k, q in enumerate(_postures(arm, rng, robot)):
        pose = [*common, f"initial.q={_yaml(q)}"]
        dirs = np.array([_unit(rng, m) for _ in range(4 * per)])
        mdb = fdi.minimum_detectable_bias(load_config(CONFIGS / f"{arm}.yaml", pose), dirs)
        for _ in range(per):
            amp = rng.uniform(-20.0, 20.0, size=m)
            out.append(("none", k, "healthy", [*pose, f"interaction.amplitude={_yaml(amp)}"], {}))
        for i in range(3 * per):
            times = (1.0, 2.0, 4.0)[i % 3]
            b = times * mdb[i] * dirs[i]
            if np.isfinite(mdb[i]):
                over = [*pose, f"fault.value={_yaml(b)}"]
                out.append(("bias", k, "fault", over, {"size": times}))
        for _ in range(per):
            d = 20.0 * _unit(rng, m)
            spec = f"fault={{kind: drift, onset: {ONSET}, value: {_yaml(d)}, duration: 0.5}}"
            out.append(("drift", k, "fault", [*pose, spec], {}))
        for i in range(6 * per):
            size = (15.0, 30.0, 60.0)[i % 3]
            link = links[int(rng.integers(len(links)))]
            point = rng.uniform(0.03, 0.08) * _unit(rng, 3)
            spec = _push(link, point, size * _unit(rng, 3), ONSET)
            out.append(("contact", k, "healthy", [*pose, spec], {"size": size, "link": link}))
        for link in links[-2:]:
            for axis in range(6):
                force = np.zeros(3)
                force[axis % 3] = 30.0 if axis < 3 else -30.0
                point = rng.uniform(0.03, 0.08) * _unit(rng, 3)
                spec = _push(link, point, force, ONSET)
                out.append(
                    ("near_wrist", k, "healthy", [*pose, spec], {"size": 30.0, "link": link})
                )
        for _ in range(per):
            f = 100.0 * _unit(rng, m)
            spec = (
                f"interaction={{kind: step, amplitude: {_yaml(f)}, onset: {ONSET}, duration: 0.02}}"
            )
            out.append(("impact", k, "healthy", [*pose, spec], {}))
        for _ in range(per):
            f = 60.0 * _unit(rng, m)
            spec = f"interaction={{kind: step, amplitude: {_yaml(f)}, onset: {ONSET}}}"
            sine = (
                f"trajectory={{kind: sine, amplitude: {_yaml(np.full(m, 0.05))}, frequency: 0.5}}"
            )
            out.append(("moving_step", k, "healthy", [*pose, spec, sine], {}))
        for i in range(per):
            d = _unit(rng, m)
            b = 2.0 * mdb[3 * per + i] * d if np.isfinite(mdb[3 * per + i]) else 20.0 * d
            link = links[int(rng.integers(len(links)))]
            point = rng.uniform(0.03, 0.08) * _unit(rng, 3)
            spec = _push(link, point, 30.0 * _unit(rng, 3), ONSET - 0.4)
            over = [*pose, spec, f"fault.value={_yaml(b)}"]
            out.append(("contact_bias", k, "fault", over, {"link": link}))
    return out


def run_arm(
    arm: str, per: int, seed: int, plant: str = "pinocchio", extra: tuple[str, ...] = ()
) -> list[dict]:
    plan = draws(arm, per, seed)
    base = load_config(CONFIGS / f"{arm}.yaml")
    robot = base.robot.build()
    order = {link_name(robot, j): j for j in range(1, robot.model.njoints)}
    engine = f"plant.engine={plant}"
    configs = [load_config(CONFIGS / f"{arm}.yaml", [*o, engine, *extra]) for _, _, _, o, _ in plan]
    out = fdi.simulate_batch(configs, [p[2] for p in plan], robots={base.robot: robot})
    rows = []
    for (truth, k, _, _, drawn), r in zip(plan, out, strict=True):
        s = r.summary
        rows.append(
            {
                "truth": truth,
                "posture": k,
                **drawn,
                "diagnosis": s.diagnosis,
                "time": s.diagnosis_time,
                "final": s.diagnosis_final,
                "ever_sf": any(d == "sensor_fault" for _, d in s.diagnosis_changes),
                "true_joint": order.get(drawn.get("link")),
                "found_joint": order.get(s.contact_link) if s.contact_link else None,
                # w starts at zero and learns only what is diagnosed a sensor fault
                "learned": float(np.linalg.norm(s.fault_estimate_final)),
            }
        )
    return rows


def _delays(rows: list[dict], truth: str, diag: str) -> str:
    d = [1e3 * (r["time"] - ONSET) for r in rows if r["truth"] == truth and r["diagnosis"] == diag]
    return f"{np.median(d):.0f} ({max(d):.0f}) ms, {len(d)} runs" if d else "-"


def report(arm: str, rows: list[dict]) -> None:
    print(f"\n## {arm}: {len(rows)} runs\n")
    print("| truth \\ first diagnosis | " + " | ".join(DIAGNOSES) + " | sensor_fault at any time |")
    print("|---|" + "---|" * (len(DIAGNOSES) + 1))
    for truth in TRUTHS:
        sel = [r for r in rows if r["truth"] == truth]
        c = Counter(r["diagnosis"] for r in sel)
        cells = [str(c[d]) for d in DIAGNOSES]
        print(
            f"| {truth} ({len(sel)}) | "
            + " | ".join(cells)
            + f" | {sum(r['ever_sf'] for r in sel)} |"
        )
    print("\nbias by size (x minimum detectable): sensor_fault / runs")
    for times in (1.0, 2.0, 4.0):
        sel = [r for r in rows if r["truth"] == "bias" and r["size"] == times]
        print(f"- {times:g}x: {sum(r['diagnosis'] == 'sensor_fault' for r in sel)} / {len(sel)}")
    print("\ndelay after the onset, median (max):")
    for truth, diag in (
        ("bias", "sensor_fault"),
        ("contact", "contact"),
        ("contact", "ambiguous"),
        ("near_wrist", "contact"),
        ("drift", "ambiguous"),
    ):
        print(f"- {truth} -> {diag}: {_delays(rows, truth, diag)}")
    hits = [
        r for r in rows if r["truth"] in ("contact", "near_wrist") and r["diagnosis"] == "contact"
    ]
    if hits:
        exact = sum(r["found_joint"] == r["true_joint"] for r in hits)
        near = sum(
            r["found_joint"] is not None and abs(r["true_joint"] - r["found_joint"]) <= 1
            for r in hits
        )
        print(
            f"- contact link: exact in {exact} of {len(hits)} ({100 * exact / len(hits):.0f} %), "
            f"within one link in {near} ({100 * near / len(hits):.0f} %)"
        )
    ended = [r["learned"] for r in rows if r["truth"] in ("contact", "near_wrist")]
    print(
        f"- |w| change over a contact that ended: max {max(ended):.3f} N, "
        f"over 0.5 N in {sum(x > 0.5 for x in ended)} of {len(ended)}"
    )
    moving = [r["learned"] for r in rows if r["truth"] in ("moving_step", "impact")]
    print(f"- |w| learned from impacts and steps while moving: max {max(moving):.3f} N")
    harm = sum(r["ever_sf"] for r in rows if r["truth"] in HARM and r["truth"] != "contact_bias")
    big = [r for r in rows if r["truth"] == "bias" and r["size"] >= 2.0]
    sf = sum(r["diagnosis"] == "sensor_fault" for r in big)
    false = sum(r["diagnosis"] != "none" for r in rows if r["truth"] == "none")
    print(
        f"\ngoals: contacts, impacts and steps ever sensor_fault: {harm} (goal 0); "
        f"biases >= 2x diagnosed sensor_fault: {sf} / {len(big)} "
        f"({100 * sf / max(1, len(big)):.0f} %, goal >= 95 %); false diagnoses: {false} (goal 0)"
    )
    wrong = Counter(r["truth"] for r in rows if r["diagnosis"] not in RIGHT[r["truth"]])
    print(f"first diagnoses outside the right ones, by truth: {dict(wrong)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arms", nargs="+", default=["reyes_kelly", "panda", "ur5", "kinova"])
    ap.add_argument("--per", type=int, default=4, help="runs of 'none' per posture")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--plant", choices=("pinocchio", "mujoco"), default="pinocchio")
    ap.add_argument("--set", action="append", default=[], help="override every config")
    args = ap.parse_args()
    for arm in args.arms:
        start = time.perf_counter()
        report(arm, run_arm(arm, args.per, args.seed, args.plant, tuple(args.set)))
        print(f"\n({time.perf_counter() - start:.0f} s on this machine)")


if __name__ == "__main__":
    main()
