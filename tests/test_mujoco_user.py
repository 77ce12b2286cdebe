"""A user's MJCF as the plant (``plant.mjcf``): a model fdi did not write, here MuJoCo's own
import of the shipped URDF, runs as fdi's MJCF does; a renamed, extended one runs through
the joint map with its extra joint welded; a wrong map or a model that does not move as
the URDF is refused with one line."""

from __future__ import annotations

import re

import numpy as np
import pytest

import fdi
from fdi.config.experiment import load_config
from fdi.core.errors import ConfigError
from fdi.sim.mujoco_engine import mujoco_plant
from fdi.sim.setup import build_run
from fdi.world.mujoco_model import model_agreement

from .conftest import CONFIGS

mujoco = pytest.importorskip("mujoco")

REAL = CONFIGS / "reyes_kelly.yaml"
ROBOTS = CONFIGS.parent / "robots"
SHORT = ["simulation.horizon=0.6", "fault.onset=0.3", "plant.engine=mujoco"]
FRICTIONLESS = ["plant.coulomb=null"]


@pytest.fixture(scope="module")
def imported(tmp_path_factory):
    """The paper arm's URDF as MuJoCo's URDF importer writes it (MuJoCo's names, frames
    and inertia conventions: each link a body at its URDF frame, inertias diagonalised)."""
    path = tmp_path_factory.mktemp("mjcf") / "reyes_kelly_mujoco.xml"
    model = mujoco.MjModel.from_xml_path(str(ROBOTS / "reyes_kelly.urdf"))
    model.opt.gravity[:] = (0.0, -9.81, 0.0)  # the config's robot.gravity: the URDF has y up
    mujoco.mj_saveLastXML(str(path), model)
    return path


def test_an_mjcf_of_another_gravity_is_refused(tmp_path):
    path = tmp_path / "z_up.xml"
    mujoco.mj_saveLastXML(str(path), mujoco.MjModel.from_xml_path(str(ROBOTS / "reyes_kelly.urdf")))
    cfg = _cfg([*FRICTIONLESS, f"plant.mjcf={path}"])
    assert _refusal(cfg) == (
        "plant.mjcf: z_up.xml's gravity is [0.0, 0.0, -9.81] m/s^2, robot.gravity [0.0, "
        "-9.81, 0.0]: the world the observer models must be the plant's; set one to the other"
    )


def _cfg(extra):
    return load_config(REAL, [*SHORT, *extra])


def _refusal(cfg):
    """The one line with which the MuJoCo plant of cfg's fault run is refused."""
    with pytest.raises(ConfigError) as e:
        mujoco_plant(build_run(cfg, "fault"))
    return str(e.value)


def test_mujocos_import_of_the_urdf_runs_as_fdis_own_mjcf(imported):
    theirs = _cfg([*FRICTIONLESS, f"plant.mjcf={imported}"])
    ours = _cfg(FRICTIONLESS)
    plant = mujoco_plant(build_run(theirs, "fault"))
    assert plant.xml is None and plant.arm.locked == ()
    a = model_agreement(theirs.robot.build(), plant.arm, states=10, seed=3)
    assert max(a.mass, a.gravity, a.coriolis) < 1e-9, a  # the same arm, written otherwise
    for scenario in ("fault", "accommodated"):
        x, y = fdi.simulate(theirs, scenario), fdi.simulate(ours, scenario)
        assert x.summary.engine == "mujoco" and x.summary.detected
        assert x.summary.detection_time == y.summary.detection_time
        assert x.summary.diagnosis == y.summary.diagnosis
        np.testing.assert_allclose(x.series["q"], y.series["q"], rtol=0, atol=1e-9)
        np.testing.assert_allclose(x.series["w"][-1], y.series["w"][-1], rtol=0, atol=1e-6)


def _mounted(imported, tmp_path, where):
    """MuJoCo's import with the arm hung from a body placed in the world as ``where`` says
    (a scene's table)."""
    xml = imported.read_text()
    start, end = xml.index("<worldbody>") + len("<worldbody>"), xml.index("</worldbody>")
    xml = f'{xml[:start]}<body name="mount" {where}>{xml[start:end]}</body>{xml[end:]}'
    path = tmp_path / "mounted.xml"
    path.write_text(xml)
    return path


def test_an_arm_mounted_elsewhere_in_mujocos_world_runs_as_at_the_origin(imported, tmp_path):
    # only relative positions enter the forces and the sensor's conversion: the same run
    mounted = _mounted(imported, tmp_path, 'pos="0.4 -0.25 0.7"')
    x = fdi.simulate(_cfg([*FRICTIONLESS, f"plant.mjcf={mounted}"]), "fault")
    y = fdi.simulate(_cfg([*FRICTIONLESS, f"plant.mjcf={imported}"]), "fault")
    assert x.summary.detected and x.summary.detection_time == y.summary.detection_time
    assert x.summary.diagnosis == y.summary.diagnosis
    np.testing.assert_allclose(x.series["q"], y.series["q"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(x.series["f_true"], y.series["f_true"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(x.series["w"][-1], y.series["w"][-1], rtol=0, atol=1e-9)


def test_an_arm_whose_base_mujoco_turns_is_refused(imported, tmp_path):
    turned = _mounted(imported, tmp_path, 'pos="0.4 0 0" euler="0 0 0.3"')
    cfg = _cfg([*FRICTIONLESS, f"plant.mjcf={turned}"])
    assert _refusal(cfg) == (
        "plant.mjcf: mounted.xml turns the arm's base (body 'mount') by 0.3 rad in MuJoCo's "
        "world, expected within 0.0001: the person's force, the contact and the sensor are "
        "in the world's axes, which must be the URDF's; place the base unturned (anywhere)"
    )


def _renamed(imported, tmp_path):
    """MuJoCo's import with its joints renamed, a slide 'finger' with its actuator on the
    last link, and a sensor of its own before fdi's."""
    xml = imported.read_text()
    xml = xml.replace('name="joint1"', 'name="shoulder"').replace('name="joint2"', 'name="elbow"')
    finger = (
        '<body name="finger" pos="0.2 0 0"><joint name="finger" type="slide" axis="1 0 0" '
        'range="0 0.04"/><inertial pos="0 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>'
        "</body>"
    )
    last = xml.rindex("</body>")
    xml = xml[:last] + finger + xml[last:]
    tail = (
        '<actuator><motor name="grip" joint="finger" gear="1"/></actuator>'
        '<sensor><jointpos name="elbow_angle" joint="elbow"/></sensor></mujoco>'
    )
    xml = xml.replace("</mujoco>", tail)
    path = tmp_path / "renamed.xml"
    path.write_text(xml)
    return path


def test_a_renamed_mjcf_runs_through_the_joint_map_with_its_finger_welded(
    imported, tmp_path, caplog
):
    path = _renamed(imported, tmp_path)
    over = [
        *FRICTIONLESS,
        f"plant.mjcf={path}",
        "plant.joint_map={shoulder: joint1, elbow: joint2}",
    ]
    cfg = _cfg(over)
    plant = mujoco_plant(build_run(cfg, "fault"))
    assert plant.arm.locked == ("finger",) and plant.model.nu == 0 and plant.model.nv == 2
    # the welded finger's 50 g is the MJCF's and not the URDF's: M differs by it
    a = model_agreement(cfg.robot.build(), plant.arm, states=10, seed=3)
    assert 1e-4 < a.mass < 0.05, a
    with caplog.at_level("WARNING", logger="fdi"):
        r = fdi.simulate(cfg, "accommodated")
        fdi.simulate(cfg, "healthy")
    assert r.completed and r.summary.detected and r.summary.diagnosis == "sensor_fault"
    [line] = [x.getMessage() for x in caplog.records if "plant.mjcf" in x.getMessage()]
    assert re.fullmatch(
        r"fdi: plant\.mjcf: renamed\.xml: welded finger \(not in plant\.joint_map\); its M "
        r"and g differ from the URDF's by up to [0-9.]+ % and [0-9.]+ % of their largest terms "
        r"\(the observer's model is the URDF's\)",
        line,
    ), line
    assert abs(r.summary.detection_time - 0.301) < 0.003


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (
            ["plant.joint_map={shoulder: joint1, wrist: joint2}"],
            "plant.joint_map: 'wrist' is not a joint of renamed.xml (its joints: shoulder, "
            "elbow, finger)",
        ),
        (
            ["plant.joint_map={shoulder: joint1, elbow: joint3}"],
            "plant.joint_map: 'joint3' is not a joint of reyes_kelly's URDF (its joints: "
            "joint1, joint2)",
        ),
        (
            [],
            "plant.joint_map: the URDF's joints joint1, joint2 have no joint in renamed.xml "
            "(its joints: shoulder, elbow, finger); map each, MJCF name: URDF name",
        ),
        (
            ["plant.joint_map={finger: joint1, elbow: joint2}"],
            "plant.joint_map: MJCF joint 'finger' is a slide joint, URDF joint 'joint1' a hinge",
        ),
    ],
    ids=["unknown MJCF joint", "unknown URDF joint", "no map", "wrong type"],
)
def test_a_wrong_joint_map_is_one_clear_line(imported, tmp_path, extra, message):
    cfg = _cfg([*FRICTIONLESS, f"plant.mjcf={_renamed(imported, tmp_path)}", *extra])
    assert _refusal(cfg) == message


def test_an_mjcf_that_does_not_move_as_the_urdf_is_refused(imported, tmp_path):
    # the joints swapped: both hinges about z, but the elbow's frame is not the shoulder's
    cfg = _cfg(
        [
            *FRICTIONLESS,
            f"plant.mjcf={_renamed(imported, tmp_path)}",
            "plant.joint_map={shoulder: joint2, elbow: joint1}",
        ]
    )
    said = _refusal(cfg)
    assert re.fullmatch(
        r"plant\.mjcf: renamed\.xml does not move as reyes_kelly's URDF: joint 'joint1''s "
        r"frame is [0-9.]+ mm and [0-9.e-]+ rad from the URDF's at a test posture, expected "
        r"within 0\.0001; check plant\.joint_map, and that the body the first joint hangs "
        r"from is the URDF's root link",
        said,
    ), said


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (
            ["plant.engine=pinocchio", "plant.mjcf=x.xml"],
            "plant.mjcf: a key of a MuJoCo model, expected plant.engine: mujoco (got "
            "plant.engine: pinocchio)",
        ),
        (
            ["plant.collisions=true"],
            "plant.collisions: needs plant.mjcf (the MJCF fdi writes from the URDF has its "
            "joints' names and no geometry)",
        ),
        (["plant.mjcf=missing.xml"], "plant.mjcf: '{}' is not a file"),
        (
            ["plant.mjcf={mjcf}"],
            "plant.coulomb: the plant is plant.mjcf's model, whose own inertials and joints "
            "hold it; drop plant.coulomb (--set plant.coulomb=null)",
        ),
        (
            [*FRICTIONLESS, "plant.mjcf={mjcf}", "plant.coulomb.law=tanh"],
            "plant.coulomb: the plant is plant.mjcf's model, whose own inertials and joints "
            "hold it; drop plant.coulomb (--set plant.coulomb=null)",
        ),
        (
            [*FRICTIONLESS, "plant.mjcf={mjcf}", "plant.mass_scale=1.05"],
            "plant.mass_scale: the plant is plant.mjcf's model, whose own inertials and "
            "joints hold it; drop plant.mass_scale",
        ),
    ],
    ids=["engine", "collisions", "missing", "coulomb", "coulomb-law", "mass_scale"],
)
def test_the_mjcf_keys_are_checked(imported, extra, message):
    extra = [e.replace("{mjcf}", str(imported)) for e in extra]
    with pytest.raises(ConfigError) as e:
        load_config(REAL, [*SHORT, *extra])
    assert str(e.value) == message.replace("{}", str(CONFIGS / "missing.xml"))


def test_collisions_act_only_when_asked(imported, tmp_path):
    # a sphere on link 2 inside a box fixed in the world: one contact, or none without
    # plant.collisions (fdi's own MJCF has no geometry at all)
    model = mujoco.MjModel.from_xml_path(str(imported))
    data = mujoco.MjData(model)
    data.qpos[:] = load_config(REAL).simulation.q0
    mujoco.mj_kinematics(model, data)
    at = " ".join(f"{x:.6f}" for x in data.xpos[model.body("link2").id])
    block = f'<geom name="block" type="box" size="0.1 0.1 0.1" pos="{at}"/>'
    xml = imported.read_text().replace("<worldbody>", "<worldbody>" + block)
    xml = re.sub(r'(<body name="link2"[^>]*>)', r'\1<geom type="sphere" size="0.05"/>', xml)
    path = tmp_path / "blocked.xml"
    path.write_text(xml)
    contacts = {}
    for on in (False, True):
        cfg = _cfg([*FRICTIONLESS, f"plant.mjcf={path}", f"plant.collisions={str(on).lower()}"])
        plant = mujoco_plant(build_run(cfg, "healthy"))
        mujoco.mj_forward(plant.model, plant.data)
        contacts[on] = int(plant.data.ncon)
    assert contacts == {False: 0, True: 1}
