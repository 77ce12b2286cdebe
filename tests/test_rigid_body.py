"""The compiled rigid-body kernel against Pinocchio, its oracle, on every shipped arm.

At random states the kernel's M, C v + g, g, C^T v, J, J-dot v, M^-1, the placement and
the forward dynamics match Pinocchio to 1e-12 relative (norm of the difference over the
norm of Pinocchio's term).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import fdi
from fdi.model import rigid_body as rbk

from .conftest import CONFIGS, assert_close, random_states

SHIPPED = sorted(p.stem for p in CONFIGS.glob("*.yaml") if p.stem != "reyes_kelly_ideal")
TOL = 1e-12


@pytest.fixture(scope="module", params=SHIPPED)
def shipped(request):
    return fdi.load_config(CONFIGS / f"{request.param}.yaml").robot.build()


def _rel(a, b):
    return np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300)


def test_terms_match_pinocchio(shipped):
    rb = shipped.compiled
    assert rb is not None
    work, out = rbk.new_work(rb), rbk.new_terms(shipped.nv, shipped.m)
    for q, v, _ in random_states(shipped, 20, seed=40):
        assert rbk.terms(rb, work, q, v, out)
        ref = shipped.terms(q, v)
        for name in ("M", "Minv", "nle", "g", "Ctv", "bias", "p", "J", "Jdot_v", "R", "pos"):
            assert _rel(getattr(out, name), getattr(ref, name)) < TOL, name


def test_forward_dynamics_matches_aba(shipped):
    rb = shipped.compiled
    work, out = rbk.new_work(rb), rbk.new_terms(shipped.nv, shipped.m)
    acc = np.zeros(shipped.nv)
    rng = np.random.default_rng(41)
    for q, v, _ in random_states(shipped, 20, seed=42):
        tau = rng.normal(0.0, 5.0, shipped.nv)
        rbk.kinematics(rb, work, q, out)
        assert rbk.forward_dynamics(rb, work, v, tau, out, acc)
        assert _rel(acc, pin.aba(shipped.model, shipped.data, q, v, tau)) < TOL
        assert _rel(out.J, shipped.jacobian(q)) < TOL


def test_integrate_and_difference_match_pinocchio(shipped):
    rb = shipped.compiled
    q1, d = np.zeros(shipped.nq), np.zeros(shipped.nv)
    for q, v, _ in random_states(shipped, 20, seed=43):
        rbk.integrate(rb, q, v, 0.01, q1)
        assert_close(q1, pin.integrate(shipped.model, q, 0.01 * v), rtol=0.0, atol=1e-15)
        rbk.difference(rb, q, q1, d)
        assert_close(d, pin.difference(shipped.model, q, q1), rtol=0.0, atol=1e-15)


def test_ctv_is_the_coriolis_transpose_identity(shipped):
    # C^T v = Mdot v - C v, Mdot by central differences along v (the kernel uses dT/dq)
    rb = shipped.compiled
    work, out = rbk.new_work(rb), rbk.new_terms(shipped.nv, shipped.m)
    eps = 1e-6
    for q, v, _ in random_states(shipped, 5, seed=44):
        rbk.terms(rb, work, q, v, out)
        Mp = shipped.mass_matrix(shipped.integrate(q, v, eps))
        Mm = shipped.mass_matrix(shipped.integrate(q, v, -eps))
        mdot_v = (Mp - Mm) @ v / (2 * eps)
        Cv = out.nle - out.g
        assert_close(out.Ctv, mdot_v - Cv, rtol=0.0, atol=1e-6 * max(1.0, np.abs(mdot_v).max()))


def test_rotation_task_rows_and_prismatic_and_unaligned_joints(tmp_path):
    # a chain with a prismatic joint and an unaligned revolute axis, in a full pose task
    urdf = tmp_path / "mixed.urdf"
    link = (
        '<link name="{n}"><inertial><origin xyz="0.05 0.02 0.1"/><mass value="{m}"/>'
        '<inertia ixx="0.02" iyy="0.03" izz="0.015" ixy="0.001" ixz="0" iyz="0.002"/>'
        "</inertial></link>"
    )
    joint = (
        '<joint name="{n}" type="{t}"><parent link="{p}"/><child link="{c}"/>'
        '<origin xyz="0.1 0 0.2" rpy="0.3 -0.2 0.1"/><axis xyz="{a}"/>'
        '<limit lower="-2" upper="2" effort="10" velocity="1"/></joint>'
    )
    chain = [("revolute", "0 0 1"), ("prismatic", "1 0 0"), ("revolute", "0.6 0 0.8")]
    chain += [("revolute", "0 1 0"), ("prismatic", "0.6 0.8 0"), ("revolute", "1 0 0")]
    parts = ['<robot name="mixed">', link.format(n="base", m=1.0)]
    for i, (t, a) in enumerate(chain):
        parts.append(link.format(n=f"l{i}", m=1.0 + i))
        parent = "base" if i == 0 else f"l{i - 1}"
        parts.append(joint.format(n=f"j{i}", t=t, p=parent, c=f"l{i}", a=a))
    urdf.write_text("".join(parts) + "</robot>")
    robot = fdi.load_robot(urdf, ee_frame="l5", task="xyzrpy")
    kinds = {j.shortname() for j in robot.model.joints[1:]}
    assert {"JointModelPrismaticUnaligned", "JointModelRevoluteUnaligned"} & kinds
    rb = robot.compiled
    work, out = rbk.new_work(rb), rbk.new_terms(robot.nv, robot.m)
    for q, v, _ in random_states(robot, 20, seed=45):
        assert rbk.terms(rb, work, q, v, out)
        ref = robot.terms(q, v)
        for name in ("M", "Minv", "nle", "g", "Ctv", "J", "Jdot_v", "R", "pos"):
            assert _rel(getattr(out, name), getattr(ref, name)) < TOL, name


def test_unsupported_joints_are_named():
    model = pin.Model()
    jid = model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    model.appendBodyToJoint(jid, pin.Inertia.FromSphere(1.0, 0.1), pin.SE3.Identity())
    model.addBodyFrame("tip", jid, pin.SE3.Identity(), 0)
    assert rbk.unsupported_joints(model) == ["ball (JointModelSpherical)"]
    with pytest.raises(ValueError, match=r"joints the compiled kernels do not handle: ball"):
        rbk.export(model, model.getFrameId("tip"), (0, 1, 2), np.zeros(3))


def test_the_export_owns_its_arrays():
    # eigenpy hands out views of the model's memory; adding frames reallocates it, and an
    # export that kept views would then read freed memory (found by tests/test_diagnose.py)
    robot = fdi.load_robot(CONFIGS / "reyes_kelly.yaml")
    rb = rbk.export(robot.model, robot.frame_id, robot.rows, robot.damping)
    before = [np.array(a, copy=True) for a in rb]
    ee = robot.model.frames[robot.frame_id]
    for i in range(64):
        robot.model.addFrame(
            pin.Frame(
                f"extra{i}",
                ee.parentJoint,
                robot.frame_id,
                pin.SE3.Random(),
                pin.FrameType.OP_FRAME,
            )
        )
    for a, b in zip(rb, before, strict=True):
        assert np.array_equal(a, b) and (not isinstance(a, np.ndarray) or a.flags.owndata)


def test_robots_do_not_share_their_model():
    # a frame added to one Robot's model must not grow the model under another's pin.Data
    a = fdi.load_robot(CONFIGS / "reyes_kelly.yaml")
    b = fdi.load_robot(CONFIGS / "reyes_kelly.yaml")
    n = b.model.nframes
    a.model.addFrame(pin.Frame("extra", 1, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    assert b.model.nframes == n and a.model.nframes == n + 1
    assert len(b.data.oMf) == n
