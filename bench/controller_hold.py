"""Closed-loop hold: how well GraspForceController's forces reach the object in MuJoCo.

Allegro right hand in its default prism grasp (``pbd.robot.grasp_posture``), free prism, force
targets from ``optimal_contact_forces`` holding it against gravity (μ = 0.5, f_min = 1 N), ramped in
over 0.2 s, then held; 1.5 s at 1 kHz; integral force feedback off (``force_integral_gain=0``).
For three controller variants — feed-forward, with force
feedback (``force_gain=0.5``), with the soft object-wrench term (``wrench_weight=100``) — prints the
object's drift, the median / max ``|f_measured − f_commanded|`` after 0.3 s (MuJoCo's contact forces
on the prism per fingertip), fallbacks and final contacts.

Usage: ``python bench/controller_hold.py [--seconds 1.5]``
"""

from __future__ import annotations

import argparse

import mujoco
import numpy as np

from pbd.control import GraspForceController, optimal_contact_forces
from pbd.robot import load_hand
from pbd.robot.grasp_posture import contact_targets, default_prism_contacts, grasp_posture
from pbd.robot.scene import build_scene
from pbd.sensing import matsuo_prism


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=1.5)
    args = parser.parse_args()
    hand = load_hand("allegro_right")
    layout = matsuo_prism()
    scene = build_scene(hand, layout, fixture="free")
    contacts = default_prism_contacts(hand, layout)
    q0 = grasp_posture(hand, scene, contacts)
    fingers, points, outward, _ = contact_targets(hand, scene, contacts)
    order = np.argsort(fingers)
    points, normals = points[order], -outward[order]
    centre = scene.object_pose[:3].copy()
    wrench = np.array([0.0, 0.0, float(layout.object["mass"]) * 9.81, 0.0, 0.0, 0.0])
    targets = optimal_contact_forces(points, normals, 0.5, wrench, f_min=1.0, origin=centre).forces
    n_steps = round(args.seconds / scene.timestep)
    print(f"pads {[c.pad for c in contacts]}, target |f| = {np.linalg.norm(targets, axis=1).round(2).tolist()} N")
    for name, params, use_wrench in (
        ("feed-forward", {}, False),
        ("force_gain=0.5", {"force_gain": 0.5}, False),
        ("wrench_weight=100", {"wrench_weight": 100.0}, True),
    ):
        scene.reset()
        scene.set_q(q0)
        ctrl = GraspForceController(hand, mu=0.8, posture=q0, ramp_time=0.2, force_integral_gain=0.0, **params)
        ctrl.set_targets(
            targets, points, normals, np.ones(4, bool), wrench=wrench if use_wrench else None, origin=centre
        )
        start = scene.object_pose[:3].copy()
        errors = []
        for k in range(n_steps):
            scene.forward()
            tips = scene.fingertip_contacts()
            touching = tips.in_contact[:, None]
            tau = ctrl.step(
                scene.q,
                scene.qdot,
                scene.time,
                measured_forces=np.where(touching, tips.forces, np.nan),
                contact_points=np.where(touching, tips.points, np.nan),
            )
            scene.ctrl = tau
            mujoco.mj_step(scene.model, scene.data)
            if k * scene.timestep > 0.3:
                errors.append(np.max(np.linalg.norm(tips.forces - ctrl.last.forces, axis=1)))
        scene.forward()
        drift = (scene.object_pose[:3] - start) * 1e3
        print(
            f"{name:<18} drift_mm={np.round(drift, 2).tolist()} median_err_N={np.median(errors):.3f} "
            f"max_err_N={np.max(errors):.3f} fallbacks={ctrl.n_fallbacks} "
            f"in_contact={scene.fingertip_contacts().in_contact.astype(int).tolist()}"
        )


if __name__ == "__main__":
    main()
