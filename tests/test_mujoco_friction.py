"""fdi's Coulomb law on MuJoCo (``plant.coulomb.law: tanh``): MuJoCo then integrates the
friction of fdi's own plant, stage by stage, so that the two plants agree with the friction
acting; the law's callback is installed only while a plant steps, and a caller's own is
kept."""

from __future__ import annotations

import numpy as np
import pytest

from fdi.config.experiment import load_config
from fdi.core.errors import ConfigError
from fdi.sim.mujoco_engine import mujoco_plant
from fdi.sim.setup import build_run
from fdi.world.mujoco_model import import_mujoco
from fdi.world.pinocchio_plant import Plant

from .conftest import CONFIGS, assert_close

pytest.importorskip("mujoco")

REAL, PANDA = CONFIGS / "reyes_kelly.yaml", CONFIGS / "panda.yaml"
# no person's force: MuJoCo holds xfrc_applied (a moment about the centre of mass at the
# step's start) over its step where fdi's RK4 takes J(q)^T f at each stage, which alone
# parts the two by 6e-11 rad in a period; without it they integrate the same equations
NO_FORCE = {
    REAL: "interaction={kind: constant, amplitude: [0.0, 0.0]}",
    PANDA: "interaction={kind: constant, amplitude: [0.0, 0.0, 0.0]}",
}


def _plants(path, law):
    cfg = load_config(path, [NO_FORCE[path], "plant.engine=mujoco", f"plant.coulomb.law={law}"])
    setup = build_run(cfg, "healthy")
    return setup, mujoco_plant(setup)


def _walk(step, q, v, periods, dt, seed):
    """(q, v) after ``periods`` of random torques [N m], as step(t, q, v, tau) -> (q, v)."""
    rng = np.random.default_rng(seed)
    for k in range(periods):
        q, v = step(k * dt, q, v, 3.0 * rng.standard_normal(v.shape[0]))
    return q, v


@pytest.mark.parametrize("path", [REAL, PANDA], ids=["reyes_kelly", "panda"])
def test_mujoco_with_fdis_law_integrates_fdis_plant(path):
    # 100 periods of random torques from the config's posture, the friction acting: MuJoCo
    # and fdi's reference plant (Pinocchio's aba, RK4, the same substeps) agree to rounding
    # (measured: 1e-16 rad), where MuJoCo's own friction loss, or no Coulomb friction at
    # all, ends 1e-3 rad or more away
    setup, plant = _plants(path, "tanh")
    _, loss = _plants(path, "frictionloss")
    R, dt = setup.run, setup.cfg.simulation.dt
    assert R.plant.coulomb and plant.substeps == R.plant.substeps
    ref = Plant(setup.plant_robot, R.plant)
    force = (R.params.force_code, R.params.force_p, R.params.force_state)
    q0, v0 = R.q.copy(), R.v.copy()
    qa, va = _walk(lambda t, q, v, tau: ref.step(t, q, v, tau, dt, force), q0, v0, 100, dt, 5)
    bare = Plant(setup.plant_robot, R.plant._replace(coulomb=False))
    qb, _ = _walk(lambda t, q, v, tau: bare.step(t, q, v, tau, dt, force), q0, v0, 100, dt, 5)

    def mujoco(p):
        def step(t, q, v, tau):
            assert p.step(t, tau, dt)
            return p.q.copy(), p.v.copy()

        return step

    qm, vm = _walk(mujoco(plant), q0, v0, 100, dt, 5)
    ql, _ = _walk(mujoco(loss), q0, v0, 100, dt, 5)
    assert_close(qm, qa, rtol=0, atol=1e-12)
    assert_close(vm, va, rtol=0, atol=1e-10)
    assert np.abs(ql - qa).max() > 1e-3 and np.abs(qb - qa).max() > 1e-3
    assert plant.data.nefc == 0  # no friction-loss constraint: the law is a passive force


def test_fdis_law_sets_mujocos_substeps_as_it_sets_fdis():
    # the tanh's slope is a time scale on either plant; the friction loss, a constraint,
    # sets none (Kinova's light wrist: its auto substeps come from the friction)
    path = CONFIGS / "kinova.yaml"
    substeps = {
        (engine, law): build_run(
            load_config(path, [f"plant.engine={engine}", f"plant.coulomb.law={law}"]), "healthy"
        ).run.plant.substeps
        for engine, law in (("pinocchio", "tanh"), ("mujoco", "tanh"), ("mujoco", "frictionloss"))
    }
    fdis = substeps[("pinocchio", "tanh")]
    assert substeps[("mujoco", "tanh")] == fdis > substeps[("mujoco", "frictionloss")], substeps


def test_the_law_is_installed_only_while_a_plant_steps_and_a_callers_is_kept():
    mj = import_mujoco()
    setup, plant = _plants(REAL, "tanh")
    _, twin = _plants(REAL, "tanh")
    other_model = mj.MjModel.from_xml_string(plant.xml)
    other = mj.MjData(other_model)
    seen: list[bool] = []

    def theirs(model, data):  # a caller's own callback, for its own MuJoCo
        seen.append(data is other)

    dt, tau = setup.cfg.simulation.dt, np.array([2.0, -1.0])
    mj.set_mjcb_passive(theirs)
    try:
        assert plant.step(0.0, tau, dt)  # outside a run: it installs itself for the step
        assert mj.get_mjcb_passive() is theirs and seen == []
        with twin.acting():
            assert mj.get_mjcb_passive() is not theirs
            assert twin.step(0.0, tau, dt)
            mj.mj_step(other_model, other)  # another MjData meanwhile: the caller's callback
        assert mj.get_mjcb_passive() is theirs
        assert seen == [True] * 4  # RK4: one call a stage, all for the other data
        assert np.array_equal(plant.q, twin.q) and np.array_equal(plant.v, twin.v)
    finally:
        mj.set_mjcb_passive(None)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (
            ["plant.coulomb.law=frictionloss"],
            "plant.coulomb.law: got 'frictionloss', expected tanh: fdi's own plant has no "
            "friction-loss constraint (it is MuJoCo's: plant.engine: mujoco)",
        ),
        (
            ["plant.engine=mujoco", "plant.coulomb.law=stribeck"],
            "plant.coulomb.law: got 'stribeck', expected one of frictionloss, tanh",
        ),
    ],
    ids=["loss-on-fdi", "unknown"],
)
def test_the_coulomb_law_is_checked(extra, message):
    with pytest.raises(ConfigError) as e:
        load_config(REAL, extra)
    assert str(e.value) == message


def test_each_engine_has_its_own_law_by_default():
    assert load_config(REAL).plant.coulomb_law == "tanh"
    assert load_config(REAL, ["plant.engine=mujoco"]).plant.coulomb_law == "frictionloss"
