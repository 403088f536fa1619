"""Benchmark: one GraspForceController step vs one MuJoCo ``mj_step``, Allegro hand, 4 contacts.

Both are timed in the same closed loop on the same scene (``pbd.robot.build_scene``: Allegro right
hand + the Matsuo prism, 1 ms step), interleaved step by step so that machine load hits both alike:

    tau = controller.step(q, dq, t)      # kinematics + QP build + solve + torques   -> controller_step_us
    scene.data.ctrl[...] = tau
    mujoco.mj_step(model, data)          # -> mj_step_us

The hand starts in a grasp posture from ``pbd.robot.grasp_posture`` (default prism contacts) when
that succeeds, else in its ``pre_grasp`` posture (stated in the output). The four force targets are
the grasp-force QP solution holding the prism against gravity (``optimal_contact_forces``).

The same run also times the QP alone through ``qpsolvers.solve_problem`` (what the DAQP fast path
avoids), the OSQP fast path, and the step with measured contact forces and points, without and with
the integral force feedback (``force_integral_gain=100``, the default; the other controllers here
pass 0), interleaved on the same inputs (the
contact reading itself is not timed). Last line:
``controller_step_us=<median> mj_step_us=<median> ratio=<controller/mj_step>``.

Usage: ``python bench/controller_step.py [--steps 3000] [--solver daqp]``
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np
import qpsolvers

from pbd.control import GraspForceController, optimal_contact_forces
from pbd.errors import InfeasibleTargetError
from pbd.robot import load_hand
from pbd.robot.grasp_posture import contact_targets, default_prism_contacts, grasp_posture
from pbd.robot.scene import build_scene
from pbd.sensing import matsuo_prism


def _grasp(hand, scene, layout):
    """Grasp posture + per-fingertip contact points and inward normals (fingertip order)."""
    contacts = default_prism_contacts(hand, layout)
    fingers, points, normals_out, _ = contact_targets(hand, scene, contacts)
    try:
        q = grasp_posture(hand, scene, contacts)
        how = f"grasp posture on pads {[c.pad for c in contacts]}"
    except InfeasibleTargetError as exc:
        q = hand.posture("pre_grasp")
        how = f"pre_grasp posture (grasp_posture failed: {str(exc)[:80]}...)"
    order = np.argsort(fingers)
    return q, points[order], -normals_out[order], how


def _median_us(samples: list[float]) -> float:
    return float(np.median(samples) * 1e6)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--solver", default="daqp")
    args = parser.parse_args()

    hand = load_hand("allegro_right")
    layout = matsuo_prism()
    scene = build_scene(hand, layout, fixture="free")
    q0, points, normals, how = _grasp(hand, scene, layout)
    mass = float(layout.object["mass"]) if layout.object else 0.25
    wrench = np.array([0.0, 0.0, mass * 9.81, 0.0, 0.0, 0.0])
    centre = scene.object_pose[:3]
    try:
        targets = optimal_contact_forces(points, normals, 0.8, wrench, f_min=0.3, origin=centre).forces
    except InfeasibleTargetError as exc:
        targets = exc.best_effort
    scene.set_q(q0)
    m, d = scene.model, scene.data

    controller = GraspForceController(hand, solver=args.solver, mu=0.8, posture=q0, force_integral_gain=0.0)
    controller.set_targets(targets, points, normals, np.ones(4, bool), ramp_time=0.05)
    # warm up (allocations, first DAQP setup)
    for k in range(50):
        controller.step(scene.q, scene.qdot, k * 1e-3)

    ctrl_t, mj_t, solve_t = [], [], []
    perf = time.perf_counter
    for _ in range(args.steps):
        t = float(d.time)
        q, dq = scene.q, scene.qdot
        t0 = perf()
        tau = controller.step(q, dq, t)
        t1 = perf()
        scene.ctrl = tau
        t2 = perf()
        mujoco.mj_step(m, d)
        t3 = perf()
        ctrl_t.append(t1 - t0)
        mj_t.append(t3 - t2)
        solve_t.append(controller.last.solve_time)

    # QP alone: fast path vs qpsolvers dispatch, same data as the last step
    problem = controller.qp_problem()
    qps_t = []
    for _ in range(1000):
        t0 = perf()
        qpsolvers.solve_problem(problem, solver="daqp")
        qps_t.append(perf() - t0)
    osqp_ctrl = GraspForceController(hand, solver="osqp", mu=0.8, posture=q0, force_integral_gain=0.0)
    osqp_ctrl.set_targets(targets, points, normals, np.ones(4, bool), ramp_time=0.0)
    osqp_t = []
    q, dq = scene.q, scene.qdot
    for k in range(500):
        t0 = perf()
        osqp_ctrl.step(q, dq, k * 1e-3)
        osqp_t.append(perf() - t0)

    # with measurements (contact forces and points from the simulator): the same step without and with
    # the integral force feedback, interleaved on the same inputs; the first one drives the simulation
    scene.set_q(q0)
    meas = GraspForceController(hand, solver=args.solver, mu=0.8, posture=q0, force_integral_gain=0.0)
    integ = GraspForceController(hand, solver=args.solver, mu=0.8, posture=q0, force_integral_gain=100.0)
    for c in (meas, integ):
        c.set_targets(targets, points, normals, np.ones(4, bool), ramp_time=0.05)
    meas_t, integ_t = [], []
    for k in range(1000):
        scene.forward()
        tips = scene.fingertip_contacts()
        measured_points = np.where(tips.in_contact[:, None], tips.points, np.nan)
        q, dq, t = scene.q, scene.qdot, float(d.time)
        pair = ((meas, meas_t), (integ, integ_t)) if k % 2 == 0 else ((integ, integ_t), (meas, meas_t))
        for c, samples in pair:  # alternate which one runs first (cache effects)
            t0 = perf()
            tau = c.step(q, dq, t, measured_forces=tips.forces, contact_points=measured_points)
            if k >= 50:
                samples.append(perf() - t0)
            if c is meas:
                tau_meas = tau
        scene.ctrl = tau_meas
        mujoco.mj_step(m, d)

    ctrl_us, mj_us = _median_us(ctrl_t), _median_us(mj_t)
    print(f"scene: {scene.model.nv} dof, object free, start: {how}")
    print(
        f"steps={args.steps} solver={args.solver} fallbacks={controller.n_fallbacks} "
        f"contacts_in_sim_at_end={d.ncon} status_last={controller.last.status}"
    )
    print(f"qp_solve_us(fast path {args.solver})={_median_us(solve_t):.1f}")
    print(f"qp_solve_us(qpsolvers.solve_problem daqp, same QP)={_median_us(qps_t):.1f}")
    print(f"controller_step_us(osqp persistent, open loop)={_median_us(osqp_t):.1f}")
    print(
        f"controller_step_us(measured forces + points)={_median_us(meas_t):.1f} "
        f"(+ integral force feedback)={_median_us(integ_t):.1f} fallbacks={meas.n_fallbacks + integ.n_fallbacks}"
    )
    p90_ctrl, p90_mj = np.percentile(ctrl_t, 90) * 1e6, np.percentile(mj_t, 90) * 1e6
    print(f"controller_step_p90_us={p90_ctrl:.1f} mj_step_p90_us={p90_mj:.1f}")
    print(f"controller_step_us={ctrl_us:.1f} mj_step_us={mj_us:.1f} ratio={ctrl_us / mj_us:.2f}")


if __name__ == "__main__":
    main()
