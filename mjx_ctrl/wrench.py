"""The contact wrench at the wrist, measured from ``mjx.Data``: a force/torque sensor or the contact forces.

Two sources, chosen per :class:`WrenchSource` (static, hashable, resolved once from an ``mujoco.MjModel``):

``"contact"`` (default)
    The contact forces MJX's constraint solve applied to the geoms of the end-effector subtree (the sensor
    site's body and every body below it: for the Panda, gripper and fingers), summed into one wrench. Exact
    contact wrench, no gravity or inertia in it, differentiable, needs no sensor and no ``sensors=True``.
    On a *prepared* ``d`` (:func:`mjx_ctrl.sim.prepare`) the forces are those of the last constraint solve
    (the previous substep), applied at the current contact points and frames.

``"sensor"``
    MuJoCo's ``force`` / ``torque`` sensors on a site (panda.xml: ``gripper0_right_force_ee`` /
    ``gripper0_right_torque_ee`` on ``gripper0_right_ft_frame``), as a real wrist F/T sensor. MJX fills
    them in ``sensor_acc`` (run the loop with ``sensors=True``; otherwise they read 0). MuJoCo's reading is
    ``cfrc_int`` of the site's body in the site frame: the force and torque (about the site point) that the
    **parent body exerts on the subtree** (checked: an arm held still reads ``+m g`` upwards, 5.10 N for the
    Panda gripper's 0.52 kg). It contains that subtree's weight and inertia; :func:`ee_wrench` removes the
    weight at the current pose (tare) and leaves the inertial part (``m_subtree · a``, small at slow motion).

Conventions of :func:`ee_wrench`, the quantity a force controller compares with its target: the wrench
**the end-effector exerts on the environment** (pressing down on a table reads ``f_z < 0`` in the world),
world axes, torque about a given point, ``(6,)`` = ``[force (N), torque (N·m)]``.
"""

from __future__ import annotations

import dataclasses
from typing import Optional

import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx
from mujoco.mjx._src import support as _mjx_support

from mjx_ctrl.linalg import mv

SOURCES = ("contact", "sensor")
DEFAULT_SITE = "gripper0_right_ft_frame"
DEFAULT_FORCE_SENSOR = "gripper0_right_force_ee"
DEFAULT_TORQUE_SENSOR = "gripper0_right_torque_ee"


@dataclasses.dataclass(frozen=True)
class WrenchSource:
    """Where a measured wrist wrench comes from (static). Build with :meth:`from_model`."""

    kind: str  # "contact" or "sensor"
    site_id: int  # sensor site: frame of the sensor reading; its body roots the end-effector subtree
    body_id: int  # root body of the end-effector subtree
    subtree_mass: float  # kg, the subtree's mass (the sensor's tare)
    geom_mask: tuple[bool, ...]  # (ngeom,) geoms of the subtree (whose contacts count)
    force_adr: int = -1  # sensordata address of the force sensor ("sensor")
    torque_adr: int = -1  # sensordata address of the torque sensor ("sensor")

    @classmethod
    def from_model(cls, mj_model: mujoco.MjModel, kind: str = "contact", site: str = DEFAULT_SITE,
                   force_sensor: Optional[str] = None, torque_sensor: Optional[str] = None) -> "WrenchSource":
        """Resolves names. ``site``: the wrist site (its body and all bodies below it are the end-effector);
        ``force_sensor`` / ``torque_sensor`` (``kind="sensor"``): sensor names, by default the ``force`` /
        ``torque`` sensors on ``site``.

        Raises:
          ValueError: naming ``force_source``, ``force_site``, ``force_sensor`` or ``torque_sensor``.
        """
        if kind not in SOURCES:
            raise ValueError(f"force_source: expected one of {list(SOURCES)}, got {kind!r}")
        sid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SITE, site)
        if sid < 0:
            raise ValueError(f"force_site: no site named {site!r} in the model")
        body = int(mj_model.site_bodyid[sid])
        inside = np.zeros(mj_model.nbody, bool)
        inside[body] = True
        for b in range(body + 1, mj_model.nbody):  # parents come before children in MuJoCo's body order
            inside[b] = inside[int(mj_model.body_parentid[b])]
        mask = tuple(bool(inside[int(g)]) for g in mj_model.geom_bodyid)
        fadr = tadr = -1
        if kind == "sensor":
            fadr = _sensor_adr(mj_model, force_sensor, mujoco.mjtSensor.mjSENS_FORCE, sid, "force_sensor")
            tadr = _sensor_adr(mj_model, torque_sensor, mujoco.mjtSensor.mjSENS_TORQUE, sid, "torque_sensor")
        return cls(kind=kind, site_id=int(sid), body_id=body, subtree_mass=float(mj_model.body_subtreemass[body]),
                   geom_mask=mask, force_adr=fadr, torque_adr=tadr)


def _sensor_adr(mj_model, name, typ, site_id, field):
    if name is None:
        hits = [i for i in range(mj_model.nsensor)
                if mj_model.sensor_type[i] == typ and mj_model.sensor_objtype[i] == mujoco.mjtObj.mjOBJ_SITE
                and mj_model.sensor_objid[i] == site_id]
        if not hits:
            raise ValueError(f"{field}: the model has no {typ.name[6:].lower()} sensor on the force site")
        return int(mj_model.sensor_adr[hits[0]])
    i = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SENSOR, name)
    if i < 0:
        raise ValueError(f"{field}: no sensor named {name!r} in the model")
    if mj_model.sensor_type[i] != typ:
        raise ValueError(f"{field}: sensor {name!r} is not a {typ.name[6:].lower()} sensor")
    if mj_model.sensor_objid[i] != site_id or mj_model.sensor_objtype[i] != mujoco.mjtObj.mjOBJ_SITE:
        raise ValueError(f"{field}: sensor {name!r} is not on the force site")
    return int(mj_model.sensor_adr[i])


def sensor_reading(src: WrenchSource, d: mjx.Data) -> tuple[jnp.ndarray, jnp.ndarray]:
    """MuJoCo's raw ``(force (3,) N, torque (3,) N·m)``: parent on subtree, site frame, about the site."""
    if src.kind != "sensor":
        raise ValueError("force_source: sensor_reading needs a 'sensor' source")
    f = d.sensordata[src.force_adr : src.force_adr + 3]
    t = d.sensordata[src.torque_adr : src.torque_adr + 3]
    return f, t


def contact_wrench(src: WrenchSource, m: mjx.Model, d: mjx.Data, point: jnp.ndarray) -> jnp.ndarray:
    """``(6,)`` wrench the contacts apply **to** the end-effector subtree: world axes, torque about ``point``
    (3,) m. Contacts between two geoms of the subtree cancel. A model without contacts gives zeros."""
    dt = d.qpos.dtype
    con = d._impl.contact
    ncon = int(np.shape(con.dim)[0])
    if ncon == 0:
        return jnp.zeros(6, dt)
    forces, ids = [], []
    for dim in sorted(set(int(x) for x in np.asarray(con.dim))):
        f, idx = _mjx_support.contact_force_dim(m, d, dim)
        forces.append(f)
        ids.append(idx)
    f = jnp.concatenate(forces)  # (ncon, 6) contact frame: normal, tangents; torsional, rolling
    idx = np.concatenate(ids)
    frame = con.frame[idx]  # (ncon, 3, 3): rows are the contact axes in the world
    pos = con.pos[idx]
    mask = jnp.asarray(np.asarray(src.geom_mask, bool))
    g = con.geom[idx]
    # The force in the contact frame acts on geom2's body (+) and on geom1's body (-) (MuJoCo, rne_postconstraint).
    sign = mask[g[:, 1]].astype(dt) - mask[g[:, 0]].astype(dt)
    fw = jnp.einsum("ci,cij->cj", f[:, :3], frame) * sign[:, None]
    tw = jnp.einsum("ci,cij->cj", f[:, 3:], frame) * sign[:, None]
    torque = jnp.cross(pos - point, fw) + tw
    return jnp.concatenate([jnp.sum(fw, 0), jnp.sum(torque, 0)]).astype(dt)


def ee_wrench(src: WrenchSource, m: mjx.Model, d: mjx.Data, point: jnp.ndarray) -> jnp.ndarray:
    """``(6,)`` wrench the end-effector **exerts on the environment** (the module doc's convention): world
    axes, torque about ``point`` (3,) m; non-finite entries read as 0.

    ``"contact"``: minus :func:`contact_wrench`. ``"sensor"``: the reading rotated into the world, plus the
    subtree's weight ``m_s g`` acting at its centre of mass (the tare, so a still, contact-free arm reads 0).
    """
    if src.kind == "contact":
        w = -contact_wrench(src, m, d, point)
    else:
        f_s, t_s = sensor_reading(src, d)
        R = d.site_xmat[src.site_id].reshape(3, 3)
        p_s = d.site_xpos[src.site_id]
        weight = src.subtree_mass * m.opt.gravity.astype(f_s.dtype)  # (3,) N, world
        com = d.subtree_com[src.body_id]
        f = mv(R, f_s) + weight
        t_site = mv(R, t_s) + jnp.cross(com - p_s, weight)
        w = jnp.concatenate([f, t_site + jnp.cross(p_s - point, f)])
    return jnp.where(jnp.isfinite(w), w, 0.0)
