"""Measurement (not a test): normal force the grasp-force QP needs with point vs soft-finger contacts.

Allegro's default prism grasp (the contacts of ``pbd grasp-forces allegro_right``) holds the prism
against gravity plus a torque about one world axis; the soft-finger model (``contact_model="soft"``,
torsional friction of the scene) can resist a twist about a contact normal with its torsional moment.
Prints one line per torque, and last::

    soft_over_point_sum_fn_tau_z_0.01=<..>

Usage: python bench/soft_finger_gfo.py [--robot allegro_right] [--mu 0.6] [--facets 8]
"""

from __future__ import annotations

import argparse

import numpy as np

from pbd.control import optimal_contact_forces
from pbd.errors import InfeasibleTargetError
from pbd.robot import load_hand
from pbd.robot.grasp_posture import contact_targets, default_prism_contacts
from pbd.sensing import matsuo_prism


def sum_normal_force(points, normals, mu, facets, wrench, origin, model):
    """Total normal force [N] of the minimum-norm solution, or NaN when infeasible."""
    try:
        sol = optimal_contact_forces(points, normals, mu, wrench, facets=facets, origin=origin, contact_model=model)
    except InfeasibleTargetError:
        return float("nan")
    return float(np.einsum("ij,ij->i", sol.forces, normals).sum())


def main() -> None:
    """Print the total normal force for point and soft contacts over a few torques."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="allegro_right")
    parser.add_argument("--mu", type=float, default=0.6)
    parser.add_argument("--facets", type=int, default=8)
    args = parser.parse_args()
    hand = load_hand(args.robot)
    layout = matsuo_prism()
    mass = float((layout.object or {})["mass"])
    _, points, outward, _ = contact_targets(hand, layout, default_prism_contacts(hand, layout))
    normals = -outward
    origin = np.asarray(hand.config.object_pos, dtype=float)
    ratio = float("nan")
    for axis in "xz":
        for tau in (0.0, 0.005, 0.01, 0.02, 0.05):
            wrench = np.array([0.0, 0.0, mass * 9.81, 0.0, 0.0, 0.0])
            wrench[3 + "xyz".index(axis)] = tau
            point, soft = (
                sum_normal_force(points, normals, args.mu, args.facets, wrench, origin, model)
                for model in ("point", "soft")
            )
            print(f"tau_{axis}={tau:.3f} N*m  sum_fn point={point:.3f} N  soft={soft:.3f} N")
            if axis == "z" and tau == 0.01:
                ratio = soft / point
    print(f"soft_over_point_sum_fn_tau_z_0.01={ratio:.4f}")


if __name__ == "__main__":
    main()
