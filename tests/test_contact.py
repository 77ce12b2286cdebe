"""A person touching the arm away from the sensor: the contact in the plant, the momentum
observer, and the diagnosis that tells a sensor fault from a contact (docs/contact.md)."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

import fdi
from fdi.cli import sim as fdi_sim
from fdi.config.experiment import load_config
from fdi.model import rigid_body as rbk
from fdi.world.contact import no_contact
from fdi.world.pinocchio_plant import Plant
from fdi.world.plant import plant_params

from .conftest import CONFIGS, assert_close, random_states

PANDA = CONFIGS / "panda.yaml"
SHORT = ["simulation.horizon=1.5", "fault.onset=1.0", "momentum_observer={gain: 100.0}"]


def _contact(link: str, point: str, force: str, onset: float = 1.0) -> str:
    return f"contact={{link: {link}, point: {point}, force: {force}, onset: {onset}}}"


def test_the_contact_torque_is_the_virtual_work_of_the_force(arm):
    # tau . dq = F . dp_c for the point c of the last link, by finite differences along
    # pin.integrate (central, step 1e-6): J_c^T F in both plants, compiled and Pinocchio's
    rb = arm.compiled
    work = rbk.new_work(rb)
    terms = rbk.new_terms(arm.nv, arm.m)
    joint = arm.model.frames[arm.frame_id].parentJoint
    point = np.array([0.03, -0.02, 0.05])  # [m] in the joint's frame
    # Plant.contact_torque reads only the contact of its parameters
    ref = Plant(arm, SimpleNamespace(contact=no_contact()._replace(joint=joint, point=point)))
    force = np.array([3.0, -2.0, 5.0])  # [N]
    for q, _, _ in random_states(arm, 3, seed=7):
        rbk.kinematics(rb, work, q, terms)
        tau = np.zeros(arm.nv)
        rbk.point_force_torque(rb, work, joint, point, force, tau)
        assert_close(tau, ref.contact_torque(q, force), rtol=0.0, atol=1e-12)
        for i in range(arm.nv):
            dq = np.zeros(arm.nv)
            dq[i] = 1e-6
            ends = []
            for s in (1.0, -1.0):
                qs = pin.integrate(arm.model, q, s * dq)
                pin.forwardKinematics(arm.model, arm.data, qs)
                ends.append(arm.data.oMi[joint].act(point))
            assert force @ (ends[0] - ends[1]) / 2e-6 == pytest.approx(tau[i], abs=1e-6)


def test_the_joint_jacobians_are_pinocchios(arm):
    rb = arm.compiled
    work = rbk.new_work(rb)
    terms = rbk.new_terms(arm.nv, arm.m, arm.model.njoints - 1)
    for q, v, _ in random_states(arm, 3, seed=3):
        rbk.terms(rb, work, q, v, terms, True)
        assert_close(terms.Jj, arm.terms(q, v, joints=True).Jj, rtol=0.0, atol=1e-12)


def test_the_momentum_residual_is_the_filtered_contact_torque():
    # the nominal plant (--ideal: no friction, no mass error), a push of [0, 0, -40] N on
    # Panda's link 4, held: the residual is the contact's joint torque J_c^T F through the
    # observer's filter (each period's mean by the trapezoid), and zero before the onset
    point, force = [0.05, 0.0, 0.0], [0.0, 0.0, -40.0]
    cfg = load_config(PANDA, [*SHORT, _contact("panda_link4", str(point), str(force))])
    r = fdi.simulate(cfg, "healthy", ideal=True)
    t, res, q = r.series["t"], r.series["momentum_residual"], r.series["q"]
    robot = cfg.robot.build()
    plant = Plant(robot, plant_params(cfg.plant, robot.damping, ideal=True, substeps=1))
    joint = robot.model.getJointId("panda_joint4")
    plant.params = plant.params._replace(
        contact=no_contact()._replace(joint=joint, point=np.array(point))
    )
    tau_c = np.array([plant.contact_torque(qk, np.array(force)) for qk in q])
    tau_c[t < 1.0] = 0.0
    a = 1.0 - np.exp(-100.0 * 1e-3)
    expected = np.zeros_like(res)
    for k in range(1, len(t)):
        mean = 0.5 * (tau_c[k] + tau_c[k - 1]) if t[k - 1] >= 1.0 else 0.0
        expected[k] = expected[k - 1] + a * (mean - expected[k - 1])
    # from 0.1 s on: RK4's last stage of the period that ends at the onset already feels the
    # step, a sixth of a period's impulse the trapezoid does not see, forgotten by then
    late = t >= 1.1
    assert np.abs(res - expected)[late].max() < 1e-4 * np.abs(expected).max()
    assert np.abs(res[t < 1.0]).max() < 1e-6  # [N m]: the trapezoid's error on M v
    # and it converges to the contact torque: within 2 % 0.3 s (30 time constants) after
    k = int(np.searchsorted(t, 1.3))
    assert np.abs(res[k] - tau_c[k]).max() < 0.02 * np.abs(tau_c[k]).max()


def test_a_bias_is_a_sensor_fault_and_is_accommodated():
    cfg = load_config(PANDA, SHORT)
    for scenario in ("fault", "accommodated"):
        s = fdi.simulate(cfg, scenario).summary
        assert s.diagnosis == "sensor_fault" and s.contact_link is None
        assert 1.0 <= s.diagnosis_time <= 1.05  # [s]
    healthy = fdi.simulate(cfg, "healthy").summary
    assert healthy.diagnosis == "none" and healthy.diagnosis_time is None
    acc = fdi.simulate(cfg, "accommodated")
    assert acc.series["accommodating"].any()


def test_a_contact_is_reported_and_never_accommodated():
    # 60 N on Panda's link 5, 5 cm off its axis: the sensor cannot explain joints 1 to 4's
    # torques with joints 6 and 7 idle; the PI observer alarms too, and would have learned a
    # bias that does not exist
    touch = _contact("panda_link5", "[0.05, 0.0, 0.0]", "[0.0, 60.0, 0.0]")
    cfg = load_config(PANDA, [*SHORT, "accommodation.activation=after_detection", touch])
    r = fdi.simulate(cfg, "healthy")
    assert r.summary.diagnosis == "contact"
    assert r.summary.contact_link == "panda_link5"
    assert 0.0 <= r.summary.diagnosis_time - 1.0 < 0.05  # [s] after the onset, within 50 ms
    pi_alarm = fdi.simulate(cfg, "healthy").series["alarm"]
    assert pi_alarm.any()  # the paper's observer is fooled
    # even in the accommodated scenario with no sensor fault, nothing is subtracted
    moved = load_config(PANDA, [*SHORT, touch, "fault.value=[0.0, 0.0, 0.0]"])
    acc = fdi.simulate(moved, "accommodated")
    assert not acc.series["accommodating"].any()


def test_the_papers_arm_cannot_tell_a_contact_on_its_first_link():
    # n = m = 2: every joint torque is some wrist force, so the sensor explains a push on
    # link 1 as well as the contact does; the diagnosis says ambiguous, not sensor_fault.
    # (40 N there stays under the paper's friction bound: the largest ratio is 0.66)
    cfg = load_config(
        CONFIGS / "reyes_kelly.yaml",
        [
            "simulation.horizon=1.5",
            "fault.onset=1.0",
            "momentum_observer={gain: 100.0}",
            _contact("link1", "[0.2, 0.0, 0.0]", "[0.0, -100.0, 0.0]"),
        ],
    )
    s = fdi.simulate(cfg, "healthy").summary
    assert s.diagnosis == "ambiguous"


def test_both_engines_give_the_same_momentum_observer():
    touch = _contact(
        "panda_link3",
        "[0.0, 0.06, 0.0]",
        "{kind: ramp, amplitude: [30.0, 0.0, 20.0], onset: 0.0, duration: 0.1}",
    )
    cfg = load_config(
        PANDA,
        ["simulation.horizon=1.2", "fault.onset=1.0", "momentum_observer={gain: 100.0}", touch],
    )
    a = fdi.simulate(cfg, "healthy", engine="reference")
    b = fdi.simulate(cfg, "healthy")
    for key in ("q", "momentum_residual", "momentum_ratio", "diagnosis"):
        assert_close(a.series[key], b.series[key], rtol=0.0, atol=1e-9, err_msg=key)
    assert a.summary.diagnosis == b.summary.diagnosis


@pytest.mark.parametrize(
    ("setting", "message"),
    [
        (
            "contact={link: nope, force: [1.0, 0.0, 0.0], onset: 1.0}",
            "contact.link: no frame 'nope' in the model; bodies: ",
        ),
        (
            "contact={link: panda_link3, force: {kind: hand, stiffness: 1.0, damping: 1.0, "
            "offset: 0.0}, onset: 1.0}",
            "contact.force: kind 'hand' is not a time profile; expected one of constant, ramp, "
            "sine, step, tanh, or three numbers [N]",
        ),
        (
            "contact={link: panda_link3, force: [1.0, 0.0], onset: 1.0}",
            "contact.force: got [1.0, 0.0], expected a list of 3 numbers",
        ),
        (
            "contact={link: panda_link0, force: [1.0, 0.0, 0.0], onset: 1.0}",
            "contact.link: 'panda_link0' is moved by no joint of the arm (the base, or a part "
            "locked with it): a push there reaches no joint",
        ),
        (
            "momentum_observer={gain: -1.0}",
            "momentum_observer.gain: got -1.0, expected a number > 0",
        ),
    ],
)
def test_bad_contact_and_momentum_settings_are_refused(setting, message):
    with pytest.raises(fdi.ConfigError) as e:
        load_config(PANDA, [setting])
    assert str(e.value).startswith(message)


def test_the_streaming_observer_replays_the_loops_diagnosis():
    # the recorded samples through ContactObserver (Pinocchio's terms): the loop's residual
    # to 1e-9 N m and the same diagnosis, time and link
    touch = _contact("panda_link5", "[0.05, 0.0, 0.0]", "[0.0, 60.0, 0.0]")
    cfg = load_config(PANDA, [*SHORT, touch])
    r = fdi.simulate(cfg, "healthy")
    s = r.series
    obs = fdi.ContactObserver(cfg.robot.build(), cfg.momentum, cfg.simulation.dt)
    for k in range(len(s["t"])):
        tau = s["tau"][k - 1] if k else None
        est = obs.update(s["t"][k], s["q"][k], s["v_measured"][k], tau, s["f_measured"][k])
        assert_close(est.residual, s["momentum_residual"][k], rtol=0.0, atol=1e-9)
    assert (est.diagnosis, est.diagnosis_time, est.contact_link) == (
        r.summary.diagnosis,
        r.summary.diagnosis_time,
        r.summary.contact_link,
    )
    skipped = obs.update(
        s["t"][-1] + 1e-3, s["q"][-1], s["v_measured"][-1] * np.nan, None, s["f_measured"][-1]
    )
    assert not skipped.valid and np.array_equal(skipped.residual, est.residual)
    with pytest.raises(fdi.FdiError) as e:
        obs.update(0.5, s["q"][-1], s["v_measured"][-1], s["tau"][-1], s["f_measured"][-1])
    assert str(e.value) == (
        f"update: t = 0.5 s is not after the previous sample's {float(s['t'][-1]) + 1e-3!r} "
        "s; timestamps must increase"  # the skipped sample's: after an invalid one too
    )


def test_a_declared_velocity_noise_keeps_a_noisy_healthy_arm_quiet():
    # white noise of 0.002 rad/s on the measured velocity, declared as its 4-sigma
    # amplitude (seed 0): no diagnosis (largest ratio 0.39); undeclared, it crosses (1.18)
    noisy = [
        *SHORT,
        "plant.velocity_noise_std=0.002",
        "observer.uncertainty.velocity_noise=0.008",
    ]
    quiet = fdi.simulate(load_config(PANDA, noisy), "healthy")
    assert quiet.summary.diagnosis == "none" and quiet.series["momentum_ratio"].max() < 1.0
    undeclared = "momentum_observer={gain: 100.0, uncertainty: {velocity_noise: 0.0}}"
    loud = fdi.simulate(load_config(PANDA, [*noisy, undeclared]), "healthy")
    assert loud.series["momentum_ratio"].max() > 1.0


def test_fdi_diagnose_tells_the_contact_in_a_log(tmp_path, capsys):
    # fdi-sim's log of a contact run through fdi-diagnose with the same config: the same
    # diagnosis, time and link as the simulator; with the momentum observer turned off, the
    # paper's answer (the PI observer's alarm is a sensor fault)
    from fdi.cli.diagnose import main as diagnose_main

    touch = _contact("panda_link5", "[0.05, 0.0, 0.0]", "[0.0, 60.0, 0.0]")
    sets = [f"--set={s}" for s in (*SHORT, touch)]
    run = tmp_path / "run"
    args = ["--robot", str(PANDA), "--out", str(run), "--no-plots", "--scenario", "healthy"]
    assert fdi_sim.main([*args, *sets]) == 0
    sim = json.loads((run / "summary.json").read_text())["scenarios"]["healthy"]
    assert sim["diagnosis"] == "contact"
    out = tmp_path / "diag"
    log = str(run / "healthy.log.csv")
    assert diagnose_main([log, "--config", str(PANDA), "--out", str(out), "--no-plots", *sets]) == 0
    d = json.loads((out / "summary.json").read_text())
    assert (d["diagnosis"], d["contact_link"]) == (sim["diagnosis"], sim["contact_link"])
    assert d["diagnosis_time"] == pytest.approx(sim["diagnosis_time"], abs=1e-9)
    assert (
        capsys.readouterr()
        .out.splitlines()[-2]
        .endswith(f"diagnosis: contact ({sim['contact_link']})")
    )
    plain = tmp_path / "plain"
    alone = "--set=momentum_observer={enabled: false}"
    assert (
        diagnose_main([log, "--config", str(PANDA), "--out", str(plain), "--no-plots", alone]) == 0
    )
    p = json.loads((plain / "summary.json").read_text())
    assert p["diagnosis"] == ("sensor_fault" if p["detected"] else "none")


# --- issue 22: positive evidence from the reading, nothing learned from a contact ---------

ISSUE = ["simulation.horizon=1.5", "fault.onset=1.0"]  # the shipped observer, as it ships


def _run(over: list[str], scenario: str = "healthy"):
    return fdi.simulate(load_config(PANDA, [*ISSUE, *over]), scenario)


def _never_a_sensor_fault(s) -> None:
    assert s.diagnosis != "sensor_fault"
    assert all(d != "sensor_fault" for _, d in s.diagnosis_changes), s.diagnosis_changes


def test_every_shipped_config_runs_the_momentum_observer():
    for path in sorted(CONFIGS.glob("*.yaml")):
        assert load_config(path).momentum is not None, path.name
    off = load_config(PANDA, ["momentum_observer={enabled: false}"])
    assert off.momentum is None
    s = fdi.simulate(load_config(PANDA, [*ISSUE, "momentum_observer={enabled: false}"]), "fault")
    assert s.summary.diagnosis == "sensor_fault" and s.summary.declarations is None


def test_an_impact_at_the_tool_is_no_sensor_fault_and_nothing_is_learned():
    # 100 N for 20 ms at the tool: the sensor measures it, so the joint torques agree with
    # the reading's jump; the PI observer's residual crosses (its alarm is not the diagnosis)
    r = _run(["interaction={kind: step, amplitude: [100.0, 0.0, 0.0], onset: 1.0, duration: 0.02}"])
    _never_a_sensor_fault(r.summary)
    assert r.series["alarm"].any()
    assert r.summary.fault_estimate_final == [0.0, 0.0, 0.0]
    assert not r.series["accommodating"].any()


def test_a_contact_that_ends_leaves_the_estimate_where_it_was():
    # 30 N on link 4 for 0.3 s: seen, never a sensor fault, and once it ends the diagnosis
    # goes back to none with w within 0.5 N of its value before the contact (here: 0)
    r = _run(
        [_contact("panda_link4", "[0.05, 0.0, 0.0]", "[0.0, 0.0, -30.0]")[:-1] + ", duration: 0.3}"]
    )
    s = r.summary
    _never_a_sensor_fault(s)
    assert s.diagnosis in ("contact", "ambiguous") and 1.0 <= s.diagnosis_time < 1.05
    assert s.diagnosis_final == "none" and s.diagnosis_changes[-1][0] >= 1.3
    w, t = r.series["w"], r.series["t"]
    assert np.abs(w[-1] - w[np.searchsorted(t, 1.0) - 1]).max() < 0.5  # [N]
    assert r.series["alarm"].any()  # the PI observer alone would have learned it


def test_a_push_on_the_sensors_own_link_is_a_contact_there():
    # before the sensor on its link: the reading does not see it, a hypothesis does
    s = _run([_contact("panda_link7", "[0.0, 0.05, 0.02]", "[30.0, 0.0, 0.0]")]).summary
    _never_a_sensor_fault(s)
    assert s.diagnosis == "contact" and s.contact_link == "panda_link7"
    assert s.contact_links[-1] == "panda_link7"


def test_a_drift_has_no_jump_and_is_ambiguous_never_accommodated():
    # 20 N reached over 0.5 s: no reading jump to prove it a sensor fault; the safe side
    r = _run(
        ["fault={kind: drift, onset: 1.0, value: [20.0, 16.0, -12.0], duration: 0.5}"], "fault"
    )
    s = r.summary
    _never_a_sensor_fault(s)
    assert s.diagnosis == "ambiguous" and s.fault_estimate_final == [0.0, 0.0, 0.0]
    assert r.series["alarm"].any()


def test_a_bias_is_learned_as_well_as_the_paper_observer_learns_it():
    # the gate holds the adaptation back until the reading's jump is accepted as a bias (a
    # few ms): at the paper's arm, 10 s, the identification error within 0.3 N of the PI
    # observer alone's
    cfg = CONFIGS / "reyes_kelly.yaml"
    gated = fdi.simulate(load_config(cfg), "fault", record=False).summary
    alone = load_config(cfg, ["momentum_observer={enabled: false}"])
    paper = fdi.simulate(alone, "fault", record=False).summary
    assert gated.diagnosis == gated.diagnosis_final == "sensor_fault"
    assert abs(gated.identification_error_final - paper.identification_error_final) < 0.3


def test_a_force_faster_than_declared_is_reported_and_warned_in_one_line(caplog):
    # a 100 N step of the person's force: 1e5 N/s against the declared 2000 N/s
    step = "interaction={kind: step, amplitude: [100.0, 0.0, 0.0], onset: 1.0}"
    cfg = load_config(PANDA, [*ISSUE, step])
    r = fdi.simulate(cfg, "healthy")
    rate = r.summary.declarations["force_rate"]
    assert rate["exceeded_samples"] == 1 and rate["first_exceeded"] == pytest.approx(1.0, abs=1e-12)
    assert rate["observed"][0] == pytest.approx(1.0e5, rel=1e-9) and rate["declared"][0] == 2000.0
    line = (
        "healthy: the force rate exceeded its declaration (uncertainty.force_rate) on 1 "
        "samples from t = 1 s: observed 1e+05 N/s, declared 2000 N/s (axis 0); the "
        "thresholds built on it are not bounds there"
    )
    from fdi.sim.checks import run_warnings

    assert line in run_warnings(cfg, cfg.robot.build(), {"healthy": r})
    # the streaming observer says the same once, on the fdi logger, when it is committed
    s = r.series
    obs = fdi.ContactObserver(cfg.robot.build(), cfg.momentum, cfg.simulation.dt)
    with caplog.at_level("WARNING", logger="fdi"):
        for k in range(len(s["t"])):
            obs.update(
                s["t"][k],
                s["q"][k],
                s["v_measured"][k],
                s["tau"][k - 1] if k else None,
                s["f_measured"][k],
            )
    said = [rec.getMessage() for rec in caplog.records if "force rate" in rec.getMessage()]
    assert said == ["fdi: " + line.removeprefix("healthy: ")]
    d = obs.declarations()
    assert {k: d[k] for k in ("force_rate", "force_noise")} == {
        k: r.summary.declarations[k] for k in ("force_rate", "force_noise")
    }
    # the velocity check reads the model acceleration: Pinocchio's here, the compiled one there
    v = r.summary.declarations["velocity_noise"]
    assert_close(d["velocity_noise"]["observed"], v["observed"], rtol=0.0, atol=1e-12)


def test_a_bias_onset_is_not_counted_against_the_force_rate():
    # the reading's jump at a bias' onset proved a sensor fault: no force went that fast
    s = _run([], "fault").summary
    assert s.diagnosis == "sensor_fault"
    assert s.declarations["force_rate"]["exceeded_samples"] == 0
    assert max(s.declarations["force_rate"]["observed"]) < 2000.0


def test_a_step_of_the_persons_force_lasts_its_duration():
    from fdi.world.interaction import Step

    sec_step = load_config(
        PANDA, ["interaction={kind: step, amplitude: [1.0, 2.0, 3.0], onset: 0.5, duration: 0.02}"]
    ).interaction
    assert isinstance(sec_step, Step) and sec_step.duration == 0.02
    with pytest.raises(fdi.ConfigError) as e:
        load_config(
            PANDA,
            ["interaction={kind: step, amplitude: [1.0, 2.0, 3.0], onset: 0.5, duration: 0.0}"],
        )
    assert str(e.value).startswith("interaction.duration: got 0.0, expected a number > 0")


def test_the_contact_observer_is_built_from_a_config_file_alone():
    # the robot, observer and momentum_observer sections: the same observer as the one the
    # simulator's config builds, and a config that turned it off is refused by name
    def leaves(x):
        if isinstance(x, tuple):
            for y in x:
                yield from leaves(y)
        else:
            yield x

    cfg = load_config(PANDA)
    made = fdi.ContactObserver(
        cfg.robot.build(), cfg.momentum, cfg.simulation.dt, cfg.observer.stream
    )
    read = fdi.ContactObserver.from_config(PANDA)
    pairs = list(zip(leaves(read.params), leaves(made.params), strict=True))
    assert len(pairs) > 10 and all(np.array_equal(a, b) for a, b in pairs)
    assert read.policy == made.policy
    with pytest.raises(fdi.ConfigError) as e:
        fdi.ContactObserver.from_config(PANDA, ["momentum_observer={enabled: false}"])
    assert str(e.value) == (
        f"momentum_observer.enabled: false in {PANDA}, expected a config that runs the "
        "momentum observer"
    )
