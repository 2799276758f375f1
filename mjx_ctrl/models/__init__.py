"""Mesh-free MJCF robot models for mjx_ctrl.

This module deliberately imports only ``os``, ``numpy`` and ``mujoco``
(never jax): it is also used from the robosuite reference virtualenv.

Models
------
``panda.xml``
    robosuite 1.5.1's Panda with its Panda gripper, as assembled in
    ``robosuite.make("Lift", robots="Panda")``: identical names, body frames,
    inertials, joint damping/armature/frictionloss and actuators (the compiled
    values are bit-identical to robosuite's); primitive collision geometry; base
    body ``robot0_base`` at the world origin.  Only the friction cone differs
    (pyramidal instead of elliptic, see the comment in the XML).
``ur5e.xml``
    a UR5e-like 6-DoF arm built from the public UR5e DH parameters and link
    masses.
``panda_cube.xml``
    robosuite's Lift scene tuned for MJX: the Panda above, at robosuite's
    Lift placement, table, floor, a free cube, explicit contact pairs only
    (``panda_cube``; see the XML header and docs/scenes.md).

Scenes built from these files: ``panda_cube`` (grasp-and-lift),
``two_pandas`` (two prefixed Pandas facing each other across the table,
MjSpec attach, optional cube) and ``ur5e_scene`` (the UR5e beside the table).

Conventions: lengths in metres, angles in radians, quaternions in MuJoCo
``(w, x, y, z)`` order, torques in N*m, finger positions in metres.
"""

import collections
import os

import mujoco
import numpy as np

_HERE = os.path.dirname(os.path.abspath(__file__))

PANDA_XML = os.path.join(_HERE, "panda.xml")
"""Absolute path of the Panda (+ Panda gripper) MJCF file."""

UR5E_XML = os.path.join(_HERE, "ur5e.xml")
"""Absolute path of the UR5e MJCF file."""


def _const(values):
    a = np.array(values, dtype=np.float64)
    a.setflags(write=False)
    return a


# --------------------------------------------------------------------------- #
# Panda                                                                        #
# --------------------------------------------------------------------------- #

PANDA_BASE_BODY = "robot0_base"
"""Root body of the Panda; ``panda(base_pos, base_quat)`` places this body."""

PANDA_ARM_JOINTS = tuple(f"robot0_joint{i}" for i in range(1, 8))
"""The 7 arm hinge joints, base to wrist (qpos/dof addresses 0..6)."""

PANDA_ARM_ACTUATORS = tuple(f"robot0_torq_j{i}" for i in range(1, 8))
"""The 7 arm torque motors (gear 1, ctrlrange +-80 N*m for j1-j5, +-12 N*m for j6-j7)."""

PANDA_TORQUE_LIMITS = _const([80.0, 80.0, 80.0, 80.0, 80.0, 12.0, 12.0])
"""Symmetric torque limits [N*m] of ``PANDA_ARM_ACTUATORS`` (actuator ctrlrange)."""

PANDA_GRIPPER_JOINTS = ("gripper0_right_finger_joint1", "gripper0_right_finger_joint2")
"""The 2 finger slide joints (qpos/dof addresses 7, 8); ranges [0, 0.04] and [-0.04, 0] m."""

PANDA_GRIPPER_ACTUATORS = (
    "gripper0_right_gripper_finger_joint1",
    "gripper0_right_gripper_finger_joint2",
)
"""The 2 finger position servos (kp 1000 N/m, forcerange +-20 N, ctrl = target finger position in m)."""

PANDA_SITE = "gripper0_right_grip_site"
"""End-effector (grip) site on body ``gripper0_right_eef``; robosuite's controller reference frame."""

PANDA_BASE_SITE = "robot0_right_center"
"""Site at the origin of ``robot0_link0`` (robosuite's robot base frame for controllers)."""

PANDA_INIT_QPOS = _const(
    [0.0, np.pi / 16.0, 0.0, -np.pi / 2.0 - np.pi / 3.0, 0.0, np.pi - 0.2, np.pi / 4.0]
)
"""robosuite's Panda ``init_qpos`` [rad] (7 arm joints); keyframe ``home``."""

PANDA_GRIPPER_INIT_QPOS = _const([0.020833, -0.020833])
"""robosuite's Panda-gripper ``init_qpos`` [m] (finger_joint1, finger_joint2)."""

PANDA_STRETCHED_QPOS = _const([0.0] * 7)
"""All-zero arm joints: the arm points straight up and joints 1, 3 and 5 are
coaxial (identical Jacobian columns), so the 6x7 grip-site Jacobian has rank 5:
its smallest singular value is ~1e-16 (J_pos alone stays rank 3).
Note: q4 = 0 lies just outside joint 4's range [-3.0718, -0.0698]; MuJoCo
evaluates kinematics there without complaint."""


# --------------------------------------------------------------------------- #
# UR5e                                                                         #
# --------------------------------------------------------------------------- #

UR5E_DH = {"d1": 0.1625, "a2": -0.425, "a3": -0.3922, "d4": 0.1333, "d5": 0.0997, "d6": 0.0996}
"""Public UR5e DH parameters [m] used to build ``ur5e.xml``."""

UR5E_BASE_BODY = "ur5e_base"
"""Root body of the UR5e; ``ur5e(base_pos, base_quat)`` places this body."""

UR5E_ARM_JOINTS = tuple(f"ur5e_joint{i}" for i in range(1, 7))
"""The 6 hinge joints (qpos/dof addresses 0..5); ranges +-2*pi, elbow (joint3) +-pi."""

UR5E_ARM_ACTUATORS = tuple(f"ur5e_torq_j{i}" for i in range(1, 7))
"""The 6 torque motors (gear 1, ctrlrange +-150 N*m for j1-j3, +-28 N*m for j4-j6)."""

UR5E_TORQUE_LIMITS = _const([150.0, 150.0, 150.0, 28.0, 28.0, 28.0])
"""Symmetric torque limits [N*m] of ``UR5E_ARM_ACTUATORS`` (actuator ctrlrange)."""

UR5E_SITE = "ur5e_tool_site"
"""Tool site, 0.05 m beyond the flange along the flange z axis (body ``ur5e_link6``)."""

UR5E_FLANGE_SITE = "ur5e_flange_site"
"""Site at the tool flange (DH frame 6)."""

UR5E_BASE_SITE = "ur5e_base_site"
"""Site at the origin of ``ur5e_base`` (the robot base frame)."""

UR5E_INIT_QPOS = _const([0.0, -1.7, 2.0, -np.pi / 2.0 + 1.7 - 2.0, -np.pi / 2.0, 0.0])
"""Well-conditioned home pose [rad] (keyframe ``home``): tool pointing down,
condition number of the 6x6 tool-site Jacobian ~7.4."""


def _ur5e_shoulder_singular_qpos():
    # det(J) of the UR arm is proportional to s3 * s5 * (a2*c2 + a3*c23 - d5*s234).
    # Choose q2, then q3 with a2*c2 + a3*c23 = 0 and q4 = -(q2 + q3) (s234 = 0):
    # the wrist point lies in the plane spanned by the j1 and j2 axes (the UR
    # analogue of "wrist centre on the j1 axis", given the d4 shoulder offset).
    a2, a3 = UR5E_DH["a2"], UR5E_DH["a3"]
    q2 = -1.2
    q23 = -np.arccos(-a2 * np.cos(q2) / a3)
    return [0.3, q2, q23 - q2, -q23, 1.0, 0.5]


UR5E_SINGULAR_QPOS = {
    # wrist singularity: q5 = 0 makes the j4 and j6 axes parallel.
    "wrist": _const([0.0, -np.pi / 2.0, np.pi / 2.0, -np.pi / 2.0, 0.0, 0.0]),
    # elbow singularity: q3 = 0, upper arm and forearm aligned (arm stretched).
    # (q2 = -pi/2 with q3 = 0 would also be shoulder-singular, hence q2 = -1.2.)
    "elbow": _const([0.0, -1.2, 0.0, -1.0, 1.0, 0.0]),
    # shoulder singularity, see _ur5e_shoulder_singular_qpos.
    "shoulder": _const(_ur5e_shoulder_singular_qpos()),
}
"""Exactly singular UR5e configurations [rad]; the smallest singular value of
the 6x6 ``UR5E_SITE`` Jacobian is < 1e-15 (float64) at each."""


# --------------------------------------------------------------------------- #
# Loading with a base placement                                                #
# --------------------------------------------------------------------------- #


def _fmt(values, n):
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    if v.shape != (n,):
        raise ValueError(f"expected {n} values, got shape {np.shape(values)}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"non-finite values: {values!r}")
    return " ".join(repr(float(x)) for x in v)


def _set_attr(tag, attr, value):
    """Sets ``attr="value"`` in an XML opening tag (text), adding it if absent."""
    key = f' {attr}="'
    i = tag.find(key)
    if i >= 0:
        j = tag.index('"', i + len(key))
        return tag[: i + len(key)] + value + tag[j:]
    end = len(tag) - 2 if tag.endswith("/>") else len(tag) - 1
    return tag[:end].rstrip() + f"{key}{value}\"" + tag[end:]


def _place_body(xml, body_name, base_pos, base_quat):
    """Sets pos/quat of the opening tag ``<body name="body_name" ...>``."""
    start = xml.find(f'<body name="{body_name}"')
    if start < 0:
        raise ValueError(f"body {body_name!r} not found in the XML")
    end = xml.index(">", start) + 1
    tag = xml[start:end]
    if base_pos is not None:
        tag = _set_attr(tag, "pos", _fmt(base_pos, 3))
    if base_quat is not None:
        if not np.linalg.norm(np.asarray(base_quat, dtype=np.float64)) > 0:
            raise ValueError("base_quat must be nonzero")
        tag = _set_attr(tag, "quat", _fmt(base_quat, 4))
    return xml[:start] + tag + xml[end:]


def _read(path):
    with open(path, "r", encoding="utf-8") as f:
        return f.read()


def panda_xml_string(base_pos=None, base_quat=None):
    """Returns the text of ``panda.xml`` with the base body placed.

    Args:
      base_pos: (3,) position [m] of ``robot0_base`` in the world frame, or
        None for the origin.
      base_quat: (4,) orientation (w, x, y, z) of ``robot0_base`` in the world
        frame (normalized by MuJoCo), or None for identity.
    """
    return _place_body(_read(PANDA_XML), PANDA_BASE_BODY, base_pos, base_quat)


def panda(base_pos=None, base_quat=None):
    """Returns the Panda + Panda gripper ``mujoco.MjModel``.

    nq = nv = 9 (7 arm hinges, then 2 finger slides), nu = 9 (7 torque motors,
    then 2 finger position servos). See ``panda_xml_string`` for the arguments.
    """
    return mujoco.MjModel.from_xml_string(panda_xml_string(base_pos, base_quat))


def panda_arms(mj_model):
    """``(arm, gripper)``: the :class:`mjx_ctrl.Arm` descriptions of the Panda in a model built by
    :func:`panda` or :func:`panda_cube` (or any model with the same names): the 7-joint arm with its
    end-effector site ``PANDA_SITE`` and base site ``PANDA_BASE_SITE``, and the 2 finger joints."""
    from mjx_ctrl.arm import Arm

    arm = Arm.from_model(mj_model, site=PANDA_SITE, joints=PANDA_ARM_JOINTS, base_site=PANDA_BASE_SITE)
    return arm, Arm.from_model(mj_model, site=None, joints=PANDA_GRIPPER_JOINTS)


def ur5e_xml_string(base_pos=None, base_quat=None):
    """Returns the text of ``ur5e.xml`` with the base body ``ur5e_base`` placed.

    Args: as ``panda_xml_string`` (position [m], quaternion (w, x, y, z) in the
    world frame; None keeps the origin / identity).
    """
    return _place_body(_read(UR5E_XML), UR5E_BASE_BODY, base_pos, base_quat)


def ur5e(base_pos=None, base_quat=None):
    """Returns the UR5e ``mujoco.MjModel`` (nq = nv = nu = 6, torque motors)."""
    return mujoco.MjModel.from_xml_string(ur5e_xml_string(base_pos, base_quat))


ROBOSUITE_OPTIONS = {"density": 1.2, "viscosity": 2e-5, "iterations": 100, "ls_iterations": 50,
                     "tolerance": 1e-8, "impratio": 20.0, "timestep": 0.002}
"""robosuite 1.5.1's simulation options (base.xml + MuJoCo defaults). The shipped models keep
robosuite's timestep, integrator, solver and impratio but turn the air drag off and use 5 Newton /
4 line-search iterations, for MJX speed (see the comment in ``panda.xml``)."""


def robosuite_options(mj_model, cone=False):
    """Sets robosuite's exact simulation options on ``mj_model`` in place and returns it.

    With ``cone=True`` also robosuite's elliptic friction cone (needs a model with contact pairs).
    """
    for k, v in ROBOSUITE_OPTIONS.items():
        setattr(mj_model.opt, k, v)
    if cone:
        mj_model.opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    return mj_model


# --------------------------------------------------------------------------- #
# Scenes                                                                       #
# --------------------------------------------------------------------------- #

PANDA_CUBE_XML = os.path.join(_HERE, "panda_cube.xml")
"""Absolute path of the Lift-like scene (Panda + gripper, table, floor, cube); loadable as is."""

SCENE_KEYFRAME = "home"
"""Name of the initial-state keyframe of every scene (arms at their home pose, cube at rest)."""

TABLE_FULL_SIZE = _const([0.8, 0.8, 0.05])
"""robosuite Lift's ``table_full_size`` [m] (full extents of the table-top box)."""

TABLE_OFFSET = _const([0.0, 0.0, 0.8])
"""robosuite Lift's ``table_offset`` [m]: centre of the table-top surface."""

TABLE_HEIGHT = 0.8
"""World z [m] of the table-top surface."""

TABLE_BODY = "table"
"""The (fixed) table body, centre of the table-top box at (0, 0, 0.775)."""

TABLE_GEOM = "table_collision"
"""The table-top collision box (half-size 0.4 x 0.4 x 0.025, centre (0, 0, 0.775))."""

FLOOR_GEOM = "floor"
"""The floor plane at z = 0."""

CUBE_BODY = "cube"
"""The cube body (free joint ``CUBE_JOINT``)."""

CUBE_JOINT = "cube_joint"
"""The cube's free joint: in ``panda_cube`` qpos 9..15 (pos, quat w x y z) and dofs 9..14."""

CUBE_GEOM = "cube_geom"
"""The cube's box geom (density 1000, friction 1 0.005 0.0001)."""

CUBE_SITE = "cube_site"
"""Site at the cube's centre."""

CUBE_HALF_SIZE = 0.02
"""Half edge length [m] of the cube (robosuite Lift samples it in [0.020, 0.022]); mass 0.064 kg."""

CUBE_INIT_POS = _const([0.0, 0.0, 0.82])
"""Cube centre [m] resting on the table (keyframe ``home``)."""

PANDA_CUBE_BASE_POS = _const([-0.56, 0.0, 0.912])
"""robosuite Lift's ``robot0_base`` position [m] (identity orientation)."""

PANDA_CUBE_INIT_QPOS = _const(
    np.concatenate([PANDA_INIT_QPOS, PANDA_GRIPPER_INIT_QPOS, CUBE_INIT_POS, [1.0, 0.0, 0.0, 0.0]])
)
"""(16,) initial qpos of ``panda_cube`` (keyframe ``home``): arm, fingers, cube pos, cube quat."""

PANDA_CUBE_INIT_CTRL = _const(np.concatenate([np.zeros(7), PANDA_GRIPPER_INIT_QPOS]))
"""(9,) initial ctrl of ``panda_cube`` (keyframe ``home``): no arm torque, finger servos holding."""

PANDA_CUBE_PAIRS = (
    "pad1_cube", "pad2_cube", "finger1_cube", "finger2_cube",
    "cube_table", "cube_floor", "finger1_table", "finger2_table",
)
"""Names of the only contact pairs of ``panda_cube`` (everything else never collides)."""

TWO_PANDAS_PREFIXES = ("a0_", "a1_")
"""Name prefixes of the two arms of ``two_pandas`` (every robot name of panda.xml, prefixed)."""

TWO_PANDAS_BASE_POSES = (
    ((-0.56, 0.0, 0.912), (1.0, 0.0, 0.0, 0.0)),
    ((0.56, 0.0, 0.912), (0.0, 0.0, 0.0, 1.0)),
)
"""Default ((pos, quat), (pos, quat)) of the two bases: opposite table edges, facing each other
(arm ``a1_`` turned by 180 degrees about z)."""

UR5E_SCENE_BASE_POS = _const([-0.5, 0.0, TABLE_HEIGHT])
"""Default base position [m] of ``ur5e_scene``: on a pedestal at the table edge, flush with the top."""

UR5E_SCENE_BASE_QUAT = _const([0.0, 0.0, 0.0, 1.0])
"""Default base orientation of ``ur5e_scene``: turned 180 degrees about z, so that the home pose
(``UR5E_INIT_QPOS``, tool 0.42 m along the base's -x) puts the tool above the table, at about
(-0.08, 0.13, 1.12)."""


PandaNames = collections.namedtuple(
    "PandaNames",
    ["base_body", "site", "base_site", "arm_joints", "arm_actuators", "gripper_joints", "gripper_actuators"],
)
PandaNames.__doc__ = "Names of one (possibly prefixed) Panda + gripper (see ``panda_names``)."


def panda_names(prefix=""):
    """Names of the Panda whose panda.xml names carry ``prefix`` (``""``: ``panda()`` / ``panda_cube()``).

    Returns a ``PandaNames`` with ``base_body``, ``site`` (grip site), ``base_site``,
    ``arm_joints`` (7), ``arm_actuators`` (7), ``gripper_joints`` (2), ``gripper_actuators`` (2), e.g.
    ``Arm.from_model(m, site=n.site, joints=n.arm_joints, base_site=n.base_site)``.
    """
    if not isinstance(prefix, str):
        raise ValueError(f"prefix: expected a string, got {type(prefix).__name__}")
    p = prefix
    return PandaNames(
        p + PANDA_BASE_BODY,
        p + PANDA_SITE,
        p + PANDA_BASE_SITE,
        tuple(p + j for j in PANDA_ARM_JOINTS),
        tuple(p + a for a in PANDA_ARM_ACTUATORS),
        tuple(p + j for j in PANDA_GRIPPER_JOINTS),
        tuple(p + a for a in PANDA_GRIPPER_ACTUATORS),
    )


def _vec(values, n, field):
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    if v.shape != (n,):
        raise ValueError(f"{field}: expected {n} values, got shape {np.shape(values)}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{field}: non-finite values {values!r}")
    return v


def _quat(values, field):
    q = _vec(values, 4, field)
    nrm = np.linalg.norm(q)
    if not nrm > 0:
        raise ValueError(f"{field}: must be nonzero")
    return q / nrm


def _block(xml, name):
    """The text between ``<!-- name:begin`` and ``<!-- name:end -->`` (whole lines)."""
    i = xml.index(f"<!-- {name}:begin")
    i = xml.index("\n", i) + 1
    j = xml.index(f"<!-- {name}:end -->")
    return xml[:j][i:].rstrip() + "\n"


def _element(xml, tag):
    """The first ``<tag .../>`` element of ``xml`` (text)."""
    i = xml.index(f"<{tag} ")
    return xml[i : xml.index("/>", i) + 2]


def _elements(xml, tag):
    """All ``<tag .../>`` elements of ``xml`` (text, one per line; later ones override earlier ones)."""
    out, i = [], xml.find(f"<{tag} ")
    while i >= 0:
        j = xml.index("/>", i) + 2
        out.append(xml[i:j])
        i = xml.find(f"<{tag} ", j)
    return "\n  ".join(out)


def _scene_xml(model_name):
    """MJCF text of the bare table scene of ``panda_cube.xml`` (same option, floor, table and light)."""
    src = _read(PANDA_CUBE_XML)
    body = _block(src, "table")
    return (
        f'<mujoco model="{model_name}">\n  <compiler angle="radian" autolimits="true"/>\n  '
        + _elements(src, "option")
        + "\n  <worldbody>\n" + body + "  </worldbody>\n</mujoco>\n"
    )


def _set_cube(spec, cube_pos, cube_half_size):
    """Resizes / moves the cube of ``spec``; returns its new (7,) initial qpos, or None if unchanged."""
    if cube_pos is None and cube_half_size is None:
        return None
    pos = np.array(CUBE_INIT_POS)
    if cube_half_size is not None:
        h = float(_vec(cube_half_size, 1, "cube_half_size")[0])
        if not h > 0:
            raise ValueError(f"cube_half_size: must be > 0, got {cube_half_size!r}")
        spec.geom(CUBE_GEOM).size = [h, h, h]
        pos[2] = TABLE_HEIGHT + h
    if cube_pos is not None:
        pos = _vec(cube_pos, 3, "cube_pos")
    spec.body(CUBE_BODY).pos = pos
    return np.concatenate([pos, [1.0, 0.0, 0.0, 0.0]])


def panda_cube_spec(base_pos=None, base_quat=None, cube_pos=None, cube_half_size=None):
    """``mujoco.MjSpec`` of ``panda_cube.xml`` with optional changes (for further editing).

    Args:
      base_pos: (3,) world position [m] of ``robot0_base``; None keeps robosuite's
        ``PANDA_CUBE_BASE_POS`` (-0.56, 0, 0.912).
      base_quat: (4,) orientation (w, x, y, z) of ``robot0_base``; None keeps identity.
      cube_pos: (3,) initial cube centre [m]; None: ``(0, 0, TABLE_HEIGHT + half size)``.
      cube_half_size: half edge length [m]; None keeps ``CUBE_HALF_SIZE`` (0.02). The mass follows
        from the density (1000 kg/m^3).
    The keyframe ``home`` is updated to the cube's initial position.
    """
    spec = mujoco.MjSpec.from_file(PANDA_CUBE_XML)
    if base_pos is not None:
        spec.body(PANDA_BASE_BODY).pos = _vec(base_pos, 3, "base_pos")
    if base_quat is not None:
        spec.body(PANDA_BASE_BODY).quat = _quat(base_quat, "base_quat")
    cube_q = _set_cube(spec, cube_pos, cube_half_size)
    if cube_q is not None:
        key = spec.key(SCENE_KEYFRAME)
        qpos = np.array(key.qpos, dtype=np.float64)
        qpos[9:16] = cube_q
        key.qpos = qpos
    return spec


def panda_cube(base_pos=None, base_quat=None, cube_pos=None, cube_half_size=None):
    """robosuite's Lift scene for MJX: Panda + gripper, table, floor, free cube (``mujoco.MjModel``).

    nq = 16 (7 arm, 2 fingers, cube free joint), nv = 15, nu = 9 (as ``panda()``). Only the
    ``PANDA_CUBE_PAIRS`` contacts exist (finger pads / fingers with the cube, cube with table and
    floor, fingers with the table). Solver options are panda.xml's MJX budget (Newton, 5 iterations,
    4 line-search iterations, pyramidal cone, no air drag) with impratio 1; see panda_cube.xml and
    docs/scenes.md (``robosuite_options(m, cone=True)`` restores robosuite's).
    Reset with ``mujoco.mj_resetDataKeyframe(m, d, m.key(SCENE_KEYFRAME).id)`` or
    ``d.replace(qpos=m.key_qpos[0], ctrl=m.key_ctrl[0])`` in MJX.
    Arguments: see ``panda_cube_spec``; with none, equal to ``MjModel.from_xml_path(PANDA_CUBE_XML)``.
    """
    return panda_cube_spec(base_pos, base_quat, cube_pos, cube_half_size).compile()


def _sync_options(child, parent):
    # Same option values in both specs: attach then has no conflict to warn about.
    for f in ("timestep", "impratio", "density", "viscosity", "tolerance", "iterations",
              "ls_iterations", "integrator", "cone", "solver", "gravity"):
        setattr(child.option, f, getattr(parent.option, f))


def _add_pedestal(spec, name, pos):
    z = float(pos[2])
    if z > 0:
        spec.worldbody.add_geom(
            name=name, type=mujoco.mjtGeom.mjGEOM_CYLINDER, pos=[pos[0], pos[1], z / 2],
            size=[0.1, z / 2, 0], group=1, contype=0, conaffinity=0, rgba=[0.2, 0.2, 0.2, 1])


def _copy_cube(src, dst):
    """Adds ``src``'s cube body (free joint, geom, site) at the end of ``dst``'s worldbody."""
    b = src.body(CUBE_BODY)
    nb = dst.worldbody.add_body(name=CUBE_BODY, pos=b.pos, quat=b.quat)
    nb.add_freejoint(name=CUBE_JOINT)
    g = src.geom(CUBE_GEOM)
    nb.add_geom(name=CUBE_GEOM, type=g.type, size=g.size, density=g.density, group=g.group,
                contype=g.contype, conaffinity=g.conaffinity, condim=g.condim, friction=g.friction,
                solref=g.solref, solimp=g.solimp, rgba=g.rgba)
    s = src.site(CUBE_SITE)
    nb.add_site(name=CUBE_SITE, pos=s.pos, size=s.size, rgba=s.rgba)


def two_pandas_spec(base_poses=None, cube=False):
    """``mujoco.MjSpec`` of ``two_pandas`` (see there)."""
    poses = TWO_PANDAS_BASE_POSES if base_poses is None else base_poses
    if len(poses) != 2:
        raise ValueError(f"base_poses: expected 2 (pos, quat) pairs, got {len(poses)}")
    spec = mujoco.MjSpec.from_string(_scene_xml("two_pandas"))
    home_q, home_u = [], []
    for i, (prefix, (pos, quat)) in enumerate(zip(TWO_PANDAS_PREFIXES, poses)):
        pos = _vec(pos, 3, f"base_poses[{i}] pos")
        quat = _quat(quat, f"base_poses[{i}] quat")
        child = mujoco.MjSpec.from_file(PANDA_XML)
        _sync_options(child, spec)
        for k in list(child.keys):
            child.delete(k)
        frame = spec.worldbody.add_frame(pos=pos, quat=quat)
        frame.attach_body(child.body(PANDA_BASE_BODY), prefix, "")
        _add_pedestal(spec, f"{prefix}mount_visual", pos)
        home_q += [PANDA_INIT_QPOS, PANDA_GRIPPER_INIT_QPOS]
        home_u += [np.zeros(7), PANDA_GRIPPER_INIT_QPOS]
    if cube:
        src = mujoco.MjSpec.from_file(PANDA_CUBE_XML)
        _copy_cube(src, spec)  # after the arms: qpos = [a0 (9), a1 (9), cube (7)]
        scene_geoms = {CUBE_GEOM, TABLE_GEOM, FLOOR_GEOM}
        for prefix in TWO_PANDAS_PREFIXES:
            for p in src.pairs:
                g1 = p.geomname1 if p.geomname1 in scene_geoms else prefix + p.geomname1
                g2 = p.geomname2 if p.geomname2 in scene_geoms else prefix + p.geomname2
                if g1 in scene_geoms and g2 in scene_geoms and prefix != TWO_PANDAS_PREFIXES[0]:
                    continue  # cube-table / cube-floor: once
                name = p.name if (g1 in scene_geoms and g2 in scene_geoms) else prefix + p.name
                spec.add_pair(name=name, geomname1=g1, geomname2=g2, condim=p.condim,
                              friction=p.friction, solref=p.solref, solimp=p.solimp,
                              margin=p.margin, gap=p.gap)
        home_q.append(np.concatenate([CUBE_INIT_POS, [1.0, 0.0, 0.0, 0.0]]))
    spec.add_key(name=SCENE_KEYFRAME, qpos=np.concatenate(home_q), ctrl=np.concatenate(home_u))
    return spec


def two_pandas(base_poses=None, cube=False):
    """Two Pandas (with grippers) at opposite edges of the ``panda_cube`` table, facing each other.

    Built with ``mujoco.MjSpec`` attach: every robot name of panda.xml carries the prefix
    ``TWO_PANDAS_PREFIXES[i]`` (``"a0_"``, ``"a1_"``); ``panda_names(prefix)`` lists an arm's names.
    qpos: arm a0 (9), arm a1 (9)[, cube (7)]; ctrl: a0 (9), a1 (9). Options as ``panda_cube``.

    Args:
      base_poses: ((pos, quat), (pos, quat)) of the two ``robot0_base`` bodies in the world
        (quat w, x, y, z); None: ``TWO_PANDAS_BASE_POSES`` (x = -0.56 facing +x, x = +0.56 facing -x).
      cube: False: no contact pair at all (the arms, table and floor never touch: a scene for
        arm control). True: adds ``panda_cube``'s cube at the table centre and, for each arm, the
        ``panda_cube`` gripper pairs (names prefixed), plus one cube-table and one cube-floor pair.
    Keyframe ``home``: both arms at robosuite's init_qpos (and the cube at rest).
    """
    return two_pandas_spec(base_poses, cube).compile()


def ur5e_scene_xml_string(base_pos=None, base_quat=None):
    """``ur5e.xml`` with the ``panda_cube`` table, floor and solver options (MJCF text)."""
    pos = UR5E_SCENE_BASE_POS if base_pos is None else _vec(base_pos, 3, "base_pos")
    xml = ur5e_xml_string(pos, UR5E_SCENE_BASE_QUAT if base_quat is None else base_quat)
    src = _read(PANDA_CUBE_XML)
    xml = xml.replace(_element(xml, "option"), _elements(src, "option"), 1)
    z = float(pos[2])
    pedestal = ""
    if z > 0:
        pedestal = (f'    <geom name="ur5e_mount_visual" type="cylinder" pos="{float(pos[0])!r} {float(pos[1])!r} '
                    f'{z / 2!r}" size="0.1 {z / 2!r}" group="1" contype="0" conaffinity="0" '
                    'rgba="0.2 0.2 0.2 1"/>\n')
    i = xml.index("<worldbody>") + len("<worldbody>\n")
    return xml[:i] + _block(src, "table") + pedestal + xml[i:]


def ur5e_scene(base_pos=None, base_quat=None):
    """The UR5e (6-DoF) beside the ``panda_cube`` table, on a pedestal (``mujoco.MjModel``).

    nq = nv = nu = 6 (same indices and names as ``ur5e()``), keyframe ``home``. No contact pair:
    the arm never touches the table (a reaching scene). Options as ``panda_cube``.
    base_pos / base_quat default to ``UR5E_SCENE_BASE_POS`` (-0.5, 0, 0.8) and
    ``UR5E_SCENE_BASE_QUAT`` (facing the table).
    """
    return mujoco.MjModel.from_xml_string(ur5e_scene_xml_string(base_pos, base_quat))


__all__ = [
    "PANDA_XML",
    "UR5E_XML",
    "panda",
    "panda_xml_string",
    "ur5e",
    "ur5e_xml_string",
    "PANDA_BASE_BODY",
    "PANDA_ARM_JOINTS",
    "PANDA_ARM_ACTUATORS",
    "PANDA_TORQUE_LIMITS",
    "PANDA_GRIPPER_JOINTS",
    "PANDA_GRIPPER_ACTUATORS",
    "PANDA_SITE",
    "PANDA_BASE_SITE",
    "PANDA_INIT_QPOS",
    "PANDA_GRIPPER_INIT_QPOS",
    "PANDA_STRETCHED_QPOS",
    "UR5E_DH",
    "UR5E_BASE_BODY",
    "UR5E_ARM_JOINTS",
    "UR5E_ARM_ACTUATORS",
    "UR5E_TORQUE_LIMITS",
    "UR5E_SITE",
    "UR5E_FLANGE_SITE",
    "UR5E_BASE_SITE",
    "UR5E_INIT_QPOS",
    "UR5E_SINGULAR_QPOS",
    "PANDA_CUBE_XML",
    "panda_cube",
    "panda_cube_spec",
    "two_pandas",
    "two_pandas_spec",
    "ur5e_scene",
    "ur5e_scene_xml_string",
    "panda_names",
    "PandaNames",
    "SCENE_KEYFRAME",
    "TABLE_FULL_SIZE",
    "TABLE_OFFSET",
    "TABLE_HEIGHT",
    "TABLE_BODY",
    "TABLE_GEOM",
    "FLOOR_GEOM",
    "CUBE_BODY",
    "CUBE_JOINT",
    "CUBE_GEOM",
    "CUBE_SITE",
    "CUBE_HALF_SIZE",
    "CUBE_INIT_POS",
    "PANDA_CUBE_BASE_POS",
    "PANDA_CUBE_INIT_QPOS",
    "PANDA_CUBE_INIT_CTRL",
    "PANDA_CUBE_PAIRS",
    "TWO_PANDAS_PREFIXES",
    "TWO_PANDAS_BASE_POSES",
    "UR5E_SCENE_BASE_POS",
    "UR5E_SCENE_BASE_QUAT",
]
