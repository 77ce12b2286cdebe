"""Reading a URDF into a checked Pinocchio model: parse errors in urdfdom's own words,
locked joints, and a refusal of arms no physical body could be."""

from __future__ import annotations

import contextlib
import os
import stat
import sys
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pinocchio as pin

from ..core.errors import ModelError

__all__ = ["build_urdf", "check_physical", "lock_joints"]


@contextlib.contextmanager
def _captured_stderr() -> Iterator[list[str]]:
    """Capture what C++ code writes to file descriptor 2 (urdfdom reports errors there)."""
    out: list[str] = []
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield out
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            out.append(tmp.read().decode(errors="replace").strip())


MAX_URDF_BYTES = 20 * 2**20  # the largest URDF of example-robot-data is under 1 MB


def build_urdf(path: Path) -> pin.Model:
    """The Pinocchio model of the URDF file ``path``, refused in one ModelError line when
    the file is not a readable regular file of at most MAX_URDF_BYTES, or its links do not
    form a tree."""
    try:
        if path.is_dir():
            raise ModelError(f"URDF {str(path)!r} is a folder, expected a URDF file")
        if not path.exists():
            why = " (a broken symlink or a symlink loop)" if path.is_symlink() else ""
            raise ModelError(f"URDF file not found: {str(path)!r}{why}")
        info = path.stat()
        if not stat.S_ISREG(info.st_mode):
            raise ModelError(f"URDF {str(path)!r} is not a regular file (a device or a FIFO)")
        if info.st_size > MAX_URDF_BYTES:
            raise ModelError(
                f"URDF {str(path)!r}: {info.st_size} bytes, expected a URDF of at most "
                f"{MAX_URDF_BYTES}"
            )
        text = path.read_bytes()  # readable: Pinocchio's own error would not say so
    except OSError as exc:
        raise ModelError(f"URDF {str(path)!r} cannot be read: {exc.strerror or exc}") from None
    try:
        with _captured_stderr() as err:
            model = pin.buildModelFromUrdf(str(path))
    except (ValueError, RuntimeError) as exc:
        # urdfdom's own words, without the C++ source locations it appends; when it said
        # nothing (Pinocchio's own error), what is wrong with the tree, if anything
        lines = [ln.strip() for ln in (err[0] if err else "").splitlines()]
        lines = [ln.removeprefix("Error:").strip() for ln in lines if not ln.startswith("at line")]
        reason = "; ".join(ln for ln in lines if ln)
        if not reason:
            _check_tree(path, text)
        raise ModelError(f"malformed URDF {str(path)!r}: {reason or exc}") from None
    _check_tree(path, text)  # a tree Pinocchio took, links with two parents and all
    return model


def _check_tree(path: Path, text: bytes) -> None:
    """Refuse links that do not form a tree: a link that is the child of two joints, or a
    joint between links that do not exist (Pinocchio's own message would not say which)."""
    try:
        root = ElementTree.fromstring(text)
    except ElementTree.ParseError as exc:
        raise ModelError(f"malformed URDF {str(path)!r}: {exc}") from None
    links = {e.get("name") for e in root.findall("link")}
    parents: dict[str, list[str]] = {}
    for joint in root.findall("joint"):
        name = joint.get("name") or "?"
        ends: dict[str, str] = {}
        for tag in ("parent", "child"):
            end = joint.find(tag)
            link = end.get("link") if end is not None else None
            if link is None or link not in links:
                raise ModelError(
                    f"URDF {str(path)!r}: joint {name!r} names the {tag} link {link!r}, "
                    "which the URDF does not have"
                )
            ends[tag] = link
        parents.setdefault(ends["child"], []).append(name)
    for link, joints in parents.items():
        if len(joints) > 1:
            raise ModelError(
                f"URDF {str(path)!r}: link {link!r} is the child of {len(joints)} joints "
                f"({', '.join(joints)}); a kinematic tree gives each link one parent"
            )


def lock_joints(model: pin.Model, locked_joints: Sequence[str]) -> pin.Model:
    if not locked_joints:
        return model
    ids = []
    for name in locked_joints:
        if not model.existJointName(name):
            names = ", ".join(model.names[1:])
            raise ModelError(f"locked_joints: no joint {name!r} in the model; joints are: {names}")
        ids.append(model.getJointId(name))
    return pin.buildReducedModel(model, ids, pin.neutral(model))


def _body_names(model: pin.Model, joint: int) -> str:
    names = [
        f.name for f in model.frames if f.type == pin.FrameType.BODY and f.parentJoint == joint
    ]
    return ", ".join(repr(n) for n in names) or repr(model.names[joint])


def check_physical(model: pin.Model) -> None:
    """Refuse an arm no physical body could be: a negative mass, a rotational inertia that
    is not positive semi-definite or breaks the triangle inequality (a + b >= c of the
    principal moments), or a joint whose moving links have no inertia about its axis, which
    makes M singular."""
    for i in range(1, model.njoints):
        body = model.inertias[i]
        links = _body_names(model, i)
        joint = model.names[i]
        if not np.isfinite(body.mass) or body.mass < 0:
            raise ModelError(
                f"link {links} (joint {joint!r}): mass {body.mass}, expected a finite mass >= 0"
            )
        eig = np.linalg.eigvalsh(np.asarray(body.inertia))
        scale = max(float(np.abs(eig).max()), 1e-300)
        if not np.all(np.isfinite(eig)) or eig.min() < -1e-9 * scale:
            raise ModelError(
                f"link {links} (joint {joint!r}): rotational inertia with eigenvalues "
                f"{np.round(eig, 12).tolist()}, expected positive semi-definite"
            )
        if 2.0 * eig.max() > eig.sum() * (1.0 + 1e-6) + 1e-12 * scale:
            raise ModelError(
                f"link {links} (joint {joint!r}): principal inertias {np.round(eig, 12).tolist()} "
                "break a + b >= c, which no physical body can; check the URDF's <inertia>"
            )
    data = model.createData()
    M = pin.crba(model, data, pin.neutral(model))
    M = np.triu(M) + np.triu(M, 1).T
    diag = np.diag(M)
    for i in range(1, model.njoints):
        iv = model.joints[i].idx_v
        if not diag[iv] > 1e-12 * max(float(diag.max()), 1e-300):
            raise ModelError(
                f"joint {model.names[i]!r}: the links it moves ({_body_names(model, i)} and "
                "beyond) have no mass or inertia about its axis, so M is singular; give them "
                "an <inertial> or lock the joint"
            )
    if not np.all(np.linalg.eigvalsh(M) > 0):
        raise ModelError("M is not positive definite at the neutral configuration")
