"""Fingertip–object contact forces of the last solved MuJoCo step, read in a few microseconds."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import mujoco
import numpy as np

if TYPE_CHECKING:
    from pbd.robot import Scene

__all__ = ["ContactReader"]


class ContactReader:
    """Fingertip–object contact forces of the last solved step.

    Same convention as :func:`pbd.robot.contact_sensing.fingertip_contacts` (force ON the object,
    world frame, summed over the tip's contacts; mean contact point), with the geom → fingertip
    lookups precomputed so one read costs a few microseconds per contact. Points of tips without
    contact are NaN (the controller then uses its kinematic contact point).
    """

    def __init__(self, scene: Scene) -> None:
        m = scene.model
        self.model, self.data = m, scene.data
        self.n_tips = scene.hand.n_fingers
        tip_of_geom = np.full(m.ngeom, -1, dtype=np.intp)
        for j, frame in enumerate(scene.hand.fingertips):
            bid = m.body(frame).id
            geoms = np.flatnonzero((m.geom_bodyid == bid) & (m.geom_contype != 0))
            tip_of_geom[geoms] = j
        is_object = np.zeros(m.ngeom, dtype=bool)
        for g in scene.replica.geoms:
            is_object[m.geom(g).id] = True
        # (tip, sign) per ordered geom pair: +1 when geom2 is the object (force on geom2 = +frame^T f)
        self._pair: dict[tuple[int, int], tuple[int, float]] = {}
        for g_tip in np.flatnonzero(tip_of_geom >= 0):
            for g_obj in np.flatnonzero(is_object):
                self._pair[(int(g_tip), int(g_obj))] = (int(tip_of_geom[g_tip]), 1.0)
                self._pair[(int(g_obj), int(g_tip))] = (int(tip_of_geom[g_tip]), -1.0)
        self.forces = np.zeros((self.n_tips, 3))
        self.points = np.full((self.n_tips, 3), np.nan)
        self.mask = np.zeros(self.n_tips, dtype=bool)
        self._local = np.zeros(6)
        self._any = False
        self.elliptic = int(m.opt.cone) == int(mujoco.mjtCone.mjCONE_ELLIPTIC)

    def read(self) -> None:
        """Update :attr:`forces` (M, 3) [N], :attr:`points` (M, 3) [m] and :attr:`mask` (M,)."""
        d = self.data
        ncon = d.ncon
        acc: dict[int, list[float]] = {}
        if ncon:
            con = d.contact
            geom = con.geom.tolist()
            adr = con.efc_address.tolist()
            pair = self._pair
            hits = []
            for i in range(ncon):
                g = geom[i]
                hit = pair.get((g[0], g[1]))
                if hit is not None and adr[i] >= 0:
                    hits.append((i, hit))
            if hits:
                frames = con.frame.tolist()
                pos = con.pos.tolist()
                efc = d.efc_force
                dims = con.dim.tolist()
                local = self._local
                for i, (j, sign) in hits:
                    if self.elliptic:  # contact-frame force stored directly: normal, tangent 1, tangent 2
                        a0 = adr[i]
                        l0, l1, l2 = efc[a0 : a0 + 3].tolist() if dims[i] >= 3 else (float(efc[a0]), 0.0, 0.0)
                    else:  # pragma: no cover - pyramidal cones: let MuJoCo convert
                        mujoco.mj_contactForce(self.model, d, i, local)
                        l0, l1, l2 = local[0], local[1], local[2]
                    l0, l1, l2 = l0 * sign, l1 * sign, l2 * sign
                    f = frames[i]  # rows: normal, tangent 1, tangent 2 (world)
                    p = pos[i]
                    a = acc.get(j)
                    if a is None:
                        a = acc[j] = [0.0] * 7
                    a[0] += l0 * f[0] + l1 * f[3] + l2 * f[6]
                    a[1] += l0 * f[1] + l1 * f[4] + l2 * f[7]
                    a[2] += l0 * f[2] + l1 * f[5] + l2 * f[8]
                    a[3] += p[0]
                    a[4] += p[1]
                    a[5] += p[2]
                    a[6] += 1.0
        if not acc:
            if self._any:
                self.forces.fill(0.0)
                self.points.fill(np.nan)
                self.mask.fill(False)
                self._any = False
            return
        nan = math.nan
        fl = [[0.0, 0.0, 0.0] if j not in acc else acc[j][0:3] for j in range(self.n_tips)]
        pl = [
            [nan, nan, nan] if j not in acc else [acc[j][3] / acc[j][6], acc[j][4] / acc[j][6], acc[j][5] / acc[j][6]]
            for j in range(self.n_tips)
        ]
        self.forces[:] = fl
        self.points[:] = pl
        self.mask[:] = [j in acc for j in range(self.n_tips)]
        self._any = True
