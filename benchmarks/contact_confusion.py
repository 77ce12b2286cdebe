"""Sensor fault or contact: the confusion matrix of the diagnosis (docs/contact.md).

For each arm (Panda, UR5, Kinova, and the paper's arm for its ambiguity), at its shipped
posture and at two postures drawn around it, runs of three truths, each seeded:

- none: no fault, no contact, the person's force drawn in a 40 N cube;
- bias: a wrist-sensor bias of 10, 20 or 40 N along a random direction, from the onset;
- contact: a push of 15, 30 or 60 N in a random direction on a random link of the chain
  (the sensor's own link included), at a random point 3 to 8 cm from the link's origin.

Each run: the shipped config with ``momentum_observer: {gain: 100}``, the event at 1 s,
0.8 s after it. Printed: the confusion matrix (truth against diagnosis), the delay of each
diagnosis, the contact link found (exact, or inner by one), and the matrix per posture.

    python contact_confusion.py [--arms panda ur5 kinova reyes_kelly] [--per 8] [--seed 0]
"""

from __future__ import annotations

import argparse
import dataclasses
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
TRUTHS = ("none", "bias", "contact")


def _unit(rng: np.random.Generator, d: int) -> np.ndarray:
    u = rng.normal(size=d)
    return u / np.linalg.norm(u)


def _yaml(x: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:.4f}" for v in x) + "]"


def draws(arm: str, per: int, seed: int) -> list[tuple[str, int, str, list[str], dict]]:
    """(truth, posture index, scenario, overrides, what was drawn) for every run."""
    base = load_config(CONFIGS / f"{arm}.yaml")
    robot = base.robot.build()
    links = [link_name(robot, int(j)) for j in contact_candidates(robot)]
    links.append(link_name(robot, robot.model.frames[robot.frame_id].parentJoint))
    model = robot.model
    lo, hi = np.full(robot.nv, -np.inf), np.full(robot.nv, np.inf)
    for j in range(1, model.njoints):  # per angle: continuous joints have no limits
        if model.nqs[j] == 1:
            lo[model.idx_vs[j]] = model.lowerPositionLimit[model.idx_qs[j]]
            hi[model.idx_vs[j]] = model.upperPositionLimit[model.idx_qs[j]]
    q0 = np.array(read_config(CONFIGS / f"{arm}.yaml")["initial"]["q"], dtype=float)  # angles
    rng = np.random.default_rng(seed)
    postures = [q0]
    for _ in range(2):  # around the shipped one, inside the limits with 10 % margin
        span = np.where(np.isfinite(hi - lo), hi - lo, 0.0)
        q = q0 + rng.uniform(-0.35, 0.35, size=q0.shape)
        lim_lo = np.where(np.isfinite(lo), lo + 0.1 * span, -np.inf)
        lim_hi = np.where(np.isfinite(hi), hi - 0.1 * span, np.inf)
        postures.append(np.clip(q, lim_lo, lim_hi))
    m = base.m
    common = [
        f"simulation.horizon={ONSET + AFTER}",
        f"fault.onset={ONSET}",
        "momentum_observer={gain: 100.0}",
    ]
    out = []
    for k, q in enumerate(postures):
        pose = [f"initial.q={_yaml(q)}"] if k else []
        for _ in range(per):
            amp = rng.uniform(-20.0, 20.0, size=m)
            out.append(
                ("none", k, "healthy", [*common, *pose, f"interaction.amplitude={_yaml(amp)}"], {})
            )
        for i in range(3 * per):
            size = (10.0, 20.0, 40.0)[i % 3]
            b = size * _unit(rng, m)
            out.append(
                ("bias", k, "fault", [*common, *pose, f"fault.value={_yaml(b)}"], {"size": size})
            )
        for i in range(6 * per):
            size = (15.0, 30.0, 60.0)[i % 3]
            link = links[int(rng.integers(len(links)))]
            point = rng.uniform(0.03, 0.08) * _unit(rng, 3)
            force = size * _unit(rng, 3)
            spec = (
                f"contact={{link: {link}, point: {_yaml(point)}, force: {_yaml(force)}, "
                f"onset: {ONSET}}}"
            )
            out.append(
                ("contact", k, "healthy", [*common, *pose, spec], {"size": size, "link": link})
            )
    return out


def run_arm(arm: str, per: int, seed: int) -> list[dict]:
    rows = []
    plan = draws(arm, per, seed)
    base = load_config(CONFIGS / f"{arm}.yaml")
    robot = base.robot.build()
    order = {link_name(robot, j): j for j in range(1, robot.model.njoints)}
    configs = [load_config(CONFIGS / f"{arm}.yaml", overrides) for _, _, _, overrides, _ in plan]
    out = fdi.simulate_batch(configs, [p[2] for p in plan], robots={base.robot: robot})
    for (truth, k, _, _, drawn), r in zip(plan, out, strict=True):
        s = r.summary
        rows.append(
            dataclasses.asdict(s)
            | {"truth": truth, "posture": k, **drawn, "true_joint": order.get(drawn.get("link"))}
            | {"found_joint": order.get(s.contact_link) if s.contact_link else None}
        )
    return rows


def report(arm: str, rows: list[dict]) -> None:
    print(f"\n## {arm}: {len(rows)} runs\n")
    print("| truth \\ diagnosis | " + " | ".join(DIAGNOSES) + " |")
    print("|---|" + "---|" * len(DIAGNOSES))
    for truth in TRUTHS:
        c = Counter(r["diagnosis"] for r in rows if r["truth"] == truth)
        total = sum(c.values())
        cells = [f"{c[d]} ({100 * c[d] / total:.0f} %)" if total else "-" for d in DIAGNOSES]
        print(f"| {truth} ({total}) | " + " | ".join(cells) + " |")
    print("\ndelay of the diagnosis after the onset [ms], median (max):")
    for truth, diag in (("bias", "sensor_fault"), ("contact", "contact")):
        d = [
            1e3 * (r["diagnosis_time"] - ONSET)
            for r in rows
            if r["truth"] == truth and r["diagnosis"] == diag and r["diagnosis_time"]
        ]
        if d:
            print(f"- {truth} -> {diag}: {np.median(d):.0f} ({max(d):.0f}), {len(d)} runs")
    hits = [r for r in rows if r["truth"] == "contact" and r["diagnosis"] == "contact"]
    if hits:
        exact = sum(r["found_joint"] == r["true_joint"] for r in hits)
        near = sum(
            r["found_joint"] is not None and 0 <= r["true_joint"] - r["found_joint"] <= 1
            for r in hits
        )
        print(
            f"- contact link: exact in {exact} of {len(hits)}, the true one or one inward in {near}"
        )
    print("\nby size (truth: share diagnosed right):")
    for truth, right in (("bias", "sensor_fault"), ("contact", "contact")):
        sizes = sorted({r["size"] for r in rows if r["truth"] == truth})
        parts = []
        for size in sizes:
            sel = [r for r in rows if r["truth"] == truth and r["size"] == size]
            parts.append(f"{size:g} N {sum(r['diagnosis'] == right for r in sel)}/{len(sel)}")
        print(f"- {truth}: " + ", ".join(parts))
    contact = [r for r in rows if r["truth"] == "contact"]
    if contact:
        print("\ncontacts by link (diagnosed contact / sensor_fault / ambiguous / none):")
        for link in sorted({r["link"] for r in contact}, key=lambda x: (len(x), x)):
            c = Counter(r["diagnosis"] for r in contact if r["link"] == link)
            print(
                f"- {link}: {c['contact']} / {c['sensor_fault']} / {c['ambiguous']} / {c['none']}"
            )
    print("\nby posture (right / all; 0 is the shipped one):")
    for k in sorted({r["posture"] for r in rows}):
        sel = [r for r in rows if r["posture"] == k]
        right = sum(
            r["diagnosis"]
            == {"none": "none", "bias": "sensor_fault", "contact": "contact"}[r["truth"]]
            for r in sel
        )
        print(f"- posture {k}: {right} / {len(sel)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arms", nargs="+", default=["panda", "ur5", "kinova", "reyes_kelly"])
    ap.add_argument("--per", type=int, default=4, help="runs of 'none' per posture (x3, x6)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    for arm in args.arms:
        start = time.perf_counter()
        rows = run_arm(arm, args.per, args.seed)
        report(arm, rows)
        print(f"\n({time.perf_counter() - start:.0f} s on this machine)")


if __name__ == "__main__":
    main()
