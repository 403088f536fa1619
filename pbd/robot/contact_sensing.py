"""What the simulated object and fingertips sense: pad readings and fingertip contact forces.

Both read MuJoCo's contact data of the LAST ``mj_forward`` (``Scene.forward``); after
``mj_step`` the contact data is one step stale, so call ``scene.forward()`` first.

* Pad readings (N,) [N]: one MuJoCo touch sensor per pad, a thin cylinder over the pad disc;
  a touch sensor sums the normal forces of the contacts whose point lies in its volume, so a
  pad reads, like a FlexiForce, the normal force pressing on its disc.
* Fingertip forces (M, 3) [N], world frame: for tip j, the sum over its contacts with the object
  of the contact force ON THE OBJECT (``mj_contactForce`` rotated out of the contact frame,
  sign chosen so a pushing tip gives a force pointing into the object;
  :func:`pbd.robot.fingertip_contacts.read_fingertip_contacts`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from pbd.robot.fingertip_contacts import FingertipContacts
from pbd.robot.scene import Scene

__all__ = ["FingertipContacts", "fingertip_contact_forces", "fingertip_contacts", "pad_readings"]


def pad_readings(scene: Scene) -> NDArray[np.float64]:
    """Normal force on each pad of the object's layout, shape (N,) [N], layout order."""
    return scene.pad_readings()


def fingertip_contacts(scene: Scene) -> FingertipContacts:
    """Forces the fingertips apply to the object and where (world frame).

    Returns
    -------
    FingertipContacts
        ``forces`` (M, 3) [N] on the object, ``points`` (M, 3) [m] mean contact position (tip
        centre if no contact), ``in_contact`` (M,) bool, ``n_contacts`` (M,) int.
    """
    return scene.fingertip_contacts()


def fingertip_contact_forces(scene: Scene) -> NDArray[np.float64]:
    """Force each fingertip applies to the object, shape (M, 3) [N], world frame."""
    return fingertip_contacts(scene).forces
