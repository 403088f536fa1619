"""What each fingertip does to the object: contact forces and points read from MuJoCo's contacts.

Reads the contact data of the LAST ``mj_forward``; the sign is chosen so a pushing tip gives a
force pointing into the object (the force ON the object). :class:`pbd.robot.Scene` calls
:func:`read_fingertip_contacts` with its own index arrays; :mod:`pbd.robot.contact_sensing` is the
public face of it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
from numpy.typing import NDArray

__all__ = ["FingertipContacts", "read_fingertip_contacts"]


@dataclass(frozen=True)
class FingertipContacts:
    """What each fingertip does to the object, world frame (after ``mj_forward``).

    Attributes
    ----------
    forces : ndarray, (M, 3) [N]
        Sum over the tip's contacts with the object of the force ON the object (pointing into
        it for a pushing tip). Zero for a tip without contact.
    points : ndarray, (M, 3) [m]
        Mean contact position; the tip sphere centre for a tip without contact (never NaN).
    in_contact : ndarray of bool, (M,)
    n_contacts : ndarray of int, (M,)
    """

    forces: NDArray[np.float64]
    points: NDArray[np.float64]
    in_contact: NDArray[np.bool_]
    n_contacts: NDArray[np.intp] = field(default_factory=lambda: np.zeros(0, dtype=np.intp))


def read_fingertip_contacts(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    tip_of_geom: NDArray[np.intp],
    is_object_geom: NDArray[np.bool_],
    tip_bodies: NDArray[np.intp],
) -> FingertipContacts:
    """Forces the M fingertips apply to the object and where, from the active contacts of ``data``.

    Parameters
    ----------
    model, data : MuJoCo model and data after ``mj_forward``
    tip_of_geom : ndarray of int, (ngeom,)
        Fingertip index of each geom, -1 for a geom of no fingertip.
    is_object_geom : ndarray of bool, (ngeom,)
        Is the geom one of the object's collision geoms?
    tip_bodies : ndarray of int, (M,)
        Body id of each fingertip (its centre is the point of a tip without contact).

    Returns
    -------
    FingertipContacts
        ``forces`` (M, 3) [N] on the object, ``points`` (M, 3) [m], ``in_contact`` (M,), ``n_contacts`` (M,).
    """
    m, d = model, data
    n_tips = len(tip_bodies)
    forces = np.zeros((n_tips, 3))
    points = np.zeros((n_tips, 3))
    count = np.zeros(n_tips, dtype=np.intp)
    local = np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        g1, g2 = int(c.geom1), int(c.geom2)
        if tip_of_geom[g1] >= 0 and is_object_geom[g2]:
            j, sign = int(tip_of_geom[g1]), 1.0  # force on geom2 (the object)
        elif tip_of_geom[g2] >= 0 and is_object_geom[g1]:
            j, sign = int(tip_of_geom[g2]), -1.0
        else:
            continue
        mujoco.mj_contactForce(m, d, i, local)
        frame = np.asarray(c.frame).reshape(3, 3)  # rows: normal (geom1 -> geom2), tangents
        forces[j] += sign * (frame.T @ local[:3])
        points[j] += c.pos
        count[j] += 1
    touching = count > 0
    points[touching] /= count[touching, None]
    if np.any(~touching):
        tips = d.xpos[tip_bodies]
        points[~touching] = tips[~touching]
    return FingertipContacts(forces=forces, points=points, in_contact=touching, n_contacts=count)
