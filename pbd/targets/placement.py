r"""Placement: where the object goes in the hand, and which surface point each fingertip touches.

The robot config describes the hand only. Its ``[grasp] cage_pos`` / ``cage_rpy`` name the frame
of the hand's grasp cage (origin: where the centre of a held object sits when the tips close
around it; z: the axis the fingers wrap around) — a property of the hand, not of an object.
:func:`plan_placement` chooses, for one demo's object, its pose relative to that frame and a
contact point on its surface for every fingertip:

1. **Candidate poses.** The object's axis (the direction its pads' normals are orthogonal to,
   the prism's axis) along the cage's z, its centre (torque origin) at the cage origin, then
   rotated about the axis (``angles`` steps over 360°) and shifted along the axis and across it
   (``offsets``): a grid of poses, deterministic.
2. **Per finger, per pose.** Candidate contacts are points of the object's surface on a regular
   grid (``grid_spacing``) plus the pad centres. A point is reachable by a fingertip when the
   finger's sampled workspace (``workspace_samples`` joint configurations within the limits,
   seeded) holds a tip-centre position within ``reach_tol`` of ``point + r_tip n``, with every
   joint at least ``joint_margin`` of its range from a limit and the sphere approaching from
   outside. Its capacity is the largest normal force the finger can press there within the
   joint torque limits: :math:`F = \min_i \tau_{max,i} / |(J_j^T n)_i|` at that configuration.
   Each finger takes the point of best value — capacity (saturated at ``force_scale``), a short
   closing from the ``pre_grasp`` tip, nearness to the object's middle along its axis, and the
   human prior: the mean force the demonstrator put on the pad under it (the loaded pads
   are the prior; the CFI's invariance to rotating or permuting the contacts lets any other place do) —
   fingers in turn, points at least two tip radii apart.
3. **Pose score.** The weakest finger's value, if the contacts' inward normals can balance (a
   positive combination of them sums to < 10 % of the force scale). The best poses are verified
   in MuJoCo (:func:`pbd.robot.grasp_posture.grasp_posture`: tips on their points, no other
   contact; IK seeded with the workspace samples), and the first ``evaluate`` verified ones are
   scored on the demo (``score_fn``: how well the contact primitives' CFI targets are matched on
   their contacts); the best wins.

The contacts are a starting point: :func:`pbd.targets.select_contacts` then moves fingertips to
neighbouring pads for each primitive's CFI targets.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pbd.errors import ConfigError, InfeasibleTargetError
from pbd.sensing.layout import SensorLayout
from pbd.targets._layout_surface import LayoutSurface
from pbd.targets.contact_selection import ContactSet

__all__ = ["Placement", "placement_of", "plan_placement", "quat_to_matrix"]


def quat_to_matrix(quat: ArrayLike) -> NDArray[np.float64]:
    """Unit quaternion (w, x, y, z) -> rotation matrix (3, 3)."""
    w, x, y, z = np.asarray(quat, dtype=np.float64) / np.linalg.norm(quat)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _matrix_to_quat(rot: NDArray[np.float64]) -> NDArray[np.float64]:
    import pinocchio as pin

    q = pin.Quaternion(np.asarray(rot, dtype=np.float64))
    out = np.array([q.w, q.x, q.y, q.z])
    return out if out[0] >= 0 else -out


@dataclass(frozen=True, eq=False)
class Placement:
    """The object's pose in the world and the planned contact of each fingertip.

    Attributes
    ----------
    pos : ndarray (3,) [m]
        Object frame origin in the world.
    quat : ndarray (4,)
        Orientation, unit quaternion (w, x, y, z).
    contacts : ContactSet or None
        Fingertip contacts (object frame; inward normals).
    info : dict
        How it was chosen (candidate poses, score, per-finger capacity, face/point per finger).
    """

    pos: NDArray[np.float64]
    quat: NDArray[np.float64]
    contacts: ContactSet | None = None
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def rotation(self) -> NDArray[np.float64]:
        return quat_to_matrix(self.quat)

    @property
    def object_pose(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``build_scene(object_pose=...)``: (pos (3,), quat_wxyz (4,))."""
        return np.asarray(self.pos, dtype=np.float64), np.asarray(self.quat, dtype=np.float64)

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"pos": np.asarray(self.pos).tolist(), "quat_wxyz": np.asarray(self.quat).tolist()}
        if self.contacts is not None:
            d["contacts"] = self.contacts.to_dict()
        d["info"] = self.info
        return d

    @classmethod
    def from_dict(cls, d: Any, where: str = "placement") -> Placement:
        try:
            pos = np.asarray(d["pos"], dtype=np.float64).reshape(3)
            quat = np.asarray(d["quat_wxyz"], dtype=np.float64).reshape(4)
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f"{where}: expected {{'pos': [x, y, z], 'quat_wxyz': [w, x, y, z]}}, got {d!r}") from exc
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(quat)) and np.linalg.norm(quat) > 1e-9):
            raise ConfigError(f"{where}: pos and quat_wxyz must be finite, quat non-zero; got {d!r}")
        return cls(pos, quat / np.linalg.norm(quat), None, dict(d.get("info") or {}))


def placement_of(targets: Any) -> Placement | None:
    """The placement stored in force targets (``ForceTargets`` or its dict: ``params["placement"]``), or None."""
    if targets is None:
        return None
    params = targets.get("params") if isinstance(targets, dict) else getattr(targets, "params", None)
    d = (params or {}).get("placement")
    return None if not d else Placement.from_dict(d, where="targets params.placement")


def cage_frame(hand: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The hand's grasp cage (robot config ``[grasp] cage_pos``, ``cage_rpy``): origin (3,), rotation (3, 3)."""
    import pinocchio as pin

    grasp = hand.config.raw.get("grasp", {})
    where = f"{hand.config.source} [grasp]"
    try:
        pos = np.asarray(grasp.get("cage_pos", hand.config.object_pos), dtype=np.float64).reshape(3)
        rpy = np.asarray(grasp.get("cage_rpy", hand.config.object_rpy), dtype=np.float64).reshape(3)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where} cage_pos / cage_rpy: expected 3 numbers each") from exc
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(rpy))):
        raise ConfigError(f"{where} cage_pos / cage_rpy must be finite")
    return pos, np.asarray(pin.rpy.rpyToMatrix(rpy))


def object_axis(layout: SensorLayout) -> NDArray[np.float64]:
    """The object's axis in its frame: the direction most orthogonal to the pads' normals (the
    eigenvector of Σ n nᵀ of smallest eigenvalue; a prism's or cylinder's axis), sign towards +z
    (or the first nonzero component)."""
    n = np.asarray(layout.normals, dtype=np.float64)
    _, vec = np.linalg.eigh(n.T @ n)
    axis = vec[:, 0]
    k = int(np.argmax(np.abs(axis)))
    return axis if axis[k] >= 0 else -axis


def _align(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation taking unit a onto unit b."""
    v = np.cross(a, b)
    c = float(a @ b)
    if np.linalg.norm(v) < 1e-12:
        if c > 0:
            return np.eye(3)
        perp = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        perp /= np.linalg.norm(perp)
        return 2 * np.outer(perp, perp) - np.eye(3)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx * (1.0 / (1.0 + c))


def _rot_z(theta: float) -> NDArray[np.float64]:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


_WORKSPACES: dict[tuple[int, int, int, float], Any] = {}


@dataclass(frozen=True)
class _Workspace:
    q: NDArray[np.float64]  # (S, n) sampled postures
    tips: NDArray[np.float64]  # (S, M, 3) tip centres
    jac: NDArray[np.float64]  # (S, M, 3, n)
    margin: NDArray[np.float64]  # (S, M) smallest joint-limit margin of the finger (share of range)
    trees: tuple[Any, ...]


def _workspace(hand: Any, n: int, seed: int, spread: float = 0.5) -> _Workspace:
    from scipy.spatial import cKDTree

    key = (id(hand), n, seed, spread)
    if key not in _WORKSPACES:
        rng = np.random.default_rng(seed)
        lo, hi = np.asarray(hand.lower, dtype=np.float64), np.asarray(hand.upper, dtype=np.float64)
        base = hand.posture("pre_grasp") if "pre_grasp" in hand.postures else 0.5 * (lo + hi)
        # the hand's own grasping region: within ±spread of its pre-grasp posture
        qs = np.clip(base + rng.uniform(-spread, spread, size=(n, hand.n_joints)), lo, hi)
        tips = np.empty((n, hand.n_fingers, 3))
        jac = np.empty((n, hand.n_fingers, 3, hand.n_joints))
        for s in range(n):
            tips[s], jac[s] = hand.fingertip_kinematics(qs[s])
        rel = np.minimum(qs - lo, hi - qs) / np.maximum(hi - lo, 1e-12)
        margin = np.stack([rel[:, hand.finger_joints[j]].min(axis=1) for j in range(hand.n_fingers)], axis=1)
        trees = tuple(cKDTree(tips[:, j]) for j in range(hand.n_fingers))
        _WORKSPACES[key] = _Workspace(qs, tips, jac, margin, trees)
    return _WORKSPACES[key]


def _balance_residual(normals: NDArray[np.float64]) -> float:
    """min ‖Σ a_j n_j‖ over a ≥ 0, Σ a = 1 (0: the inward normals can balance)."""
    from scipy.optimize import nnls

    rho = 10.0
    a_mat = np.vstack([normals.T, rho * np.ones((1, len(normals)))])
    b = np.concatenate([np.zeros(3), [rho]])
    a, _ = nnls(a_mat, b)
    return float(np.linalg.norm(normals.T @ a))


def _balance(
    choice: list[int],
    samples: list[int],
    values: list[float],
    caps: list[float],
    options: list[tuple[Any, Any, Any, Any]],
    pts: NDArray[np.float64],
    nrm: NDArray[np.float64],
    r_tip: float,
    origin: NDArray[np.float64],
    radius: float,
    passes: int,
) -> tuple[list[int], list[int], list[float], list[float]]:
    """Coordinate descent on the net wrench of unit inward forces (see ``balance_passes``)."""
    choice, samples, values, caps = list(choice), list(samples), list(values), list(caps)
    torque = np.cross(pts - origin, -nrm) / radius  # (P, 3) per unit inward force
    for _ in range(passes):
        for j, (cand, s_idx, val, cap) in enumerate(options):
            others = [c for i, c in enumerate(choice) if i != j]
            f_rest = -nrm[others].sum(axis=0)
            t_rest = torque[others].sum(axis=0)
            cost = np.linalg.norm(f_rest - nrm[cand], axis=1) ** 2 + np.linalg.norm(t_rest + torque[cand], axis=1) ** 2
            for o in others:
                cost = np.where(np.linalg.norm(pts[cand] - pts[o], axis=1) < 2.2 * r_tip, np.inf, cost)
            k = int(np.argmin(cost - 1e-3 * val))
            if np.isfinite(cost[k]):
                choice[j], samples[j], values[j], caps[j] = int(cand[k]), int(s_idx[k]), float(val[k]), float(cap[k])
    return choice, samples, values, caps


def plan_placement(
    hand: Any,
    layout: SensorLayout,
    *,
    prior: ArrayLike | None = None,
    force_scale: float = 10.0,
    prior_weight: float = 0.1,
    angles: int = 24,
    offsets: tuple[float, ...] = (-0.01, 0.0, 0.01),
    axial_offsets: tuple[float, ...] = (-0.0104, 0.0, 0.0104),
    grid_spacing: float | None = 0.006,
    workspace_samples: int = 8000,
    reach_tol: float = 0.004,
    joint_margin: float = 0.05,
    verify: int = 48,
    score_fn: Any = None,
    evaluate: int = 8,
    workspace_spread: float = 0.8,
    travel_weight: float = 1.0,
    travel_scale: float = 0.05,
    centre_weight: float = 0.0,
    centre_scale: float = 0.04,
    balance_passes: int = 2,
    balance_slack: float = 1.0,
    seed: int = 0,
) -> Placement:
    """Plan the object's pose in the hand and each fingertip's contact point (module docstring).

    Parameters
    ----------
    hand : HandModel
    layout : SensorLayout
        The demo's object (its pads give the surface, :class:`LayoutSurface`).
    prior : (N,) [N], optional
        Per-pad human force (e.g. the contact primitives' ``mean_forces`` summed): points on
        loaded pads are preferred.
    force_scale : float [N]
        Capacity above this counts as enough (the demo's largest per-contact force).
    prior_weight : float
        Weight of the prior against the (saturated, 0-1) capacity.
    angles, offsets, axial_offsets : candidate poses (rotations about the axis over 360°,
        shifts [m] across and along the axis).
    grid_spacing : float [m] or None
        Spacing of the candidate surface points (None: the pad centres only).
    workspace_samples, reach_tol, joint_margin : the fingers' sampled workspace, the distance [m]
        a sample may be from a tip target, the joint-limit margin (share of the range) required.
    travel_weight, travel_scale : float, [m]
        Points the tip reaches by closing little from ``pre_grasp`` are preferred: value
        ``+ travel_weight exp(-travel / travel_scale)`` (a short closing keeps the links where
        the pre-grasp had them, clear of the object).
    centre_weight, centre_scale : float, [m]
        Points near the object's middle along its axis are preferred (``+ centre_weight
        exp(-|axial| / centre_scale)``): short lever arms about the centre (held weight, torques).
    balance_passes, balance_slack : int, float
        Passes of the balancing refinement: each finger in turn moves, among its points whose
        value is within ``balance_slack`` of its best, to the one where unit inward forces at
        all contacts balance best (net force, net torque / the layout radius).
    workspace_spread : float [rad]
        The workspace is sampled within ± this of the ``pre_grasp`` posture (the hand's own
        grasping region; far-off configurations wrap links around the object).
    verify : int
        Best candidate poses checked in MuJoCo (:func:`pbd.robot.grasp_posture.grasp_posture`).
    score_fn : callable, optional
        ``score_fn(contacts, scene) -> float`` (lower is better), e.g. how well the demo's CFI
        targets are matched on the contacts; the first ``evaluate`` verified poses are scored
        with it and the best wins. None: the first verified pose.
    evaluate : int
    seed : int

    Raises
    ------
    InfeasibleTargetError
        No candidate pose gives every fingertip a reachable, balanced contact.
    """
    from pbd.robot.grasp_posture import grasp_posture
    from pbd.robot.scene import build_scene
    from pbd.targets.contact_selection import contact_specs

    surface = LayoutSurface.from_layout(layout)
    if grid_spacing is None:  # pad centres only
        pts, nrm = np.zeros((0, 3)), np.zeros((0, 3))
    else:
        pts, nrm, _ = surface.grid(grid_spacing)
    pads = np.asarray(layout.positions, dtype=np.float64)
    pts = np.concatenate([pts, pads])
    nrm = np.concatenate([nrm, np.asarray(layout.normals, dtype=np.float64)])
    pad_of = np.concatenate([np.full(len(pts) - len(pads), -1), np.arange(len(pads))])
    # a grid point on a pad's disc carries that pad's prior too
    d = np.linalg.norm(pts[:, None] - pads[None], axis=-1)
    near = d.min(axis=1) <= surface.pad_radius
    pad_of = np.where((pad_of < 0) & near, d.argmin(axis=1), pad_of)
    w_prior = np.zeros(len(pts))
    if prior is not None:
        pr = np.clip(np.asarray(prior, dtype=np.float64).reshape(-1), 0.0, None)
        if pr.shape != (len(pads),):
            raise ConfigError(f"placement prior: expected {len(pads)} pad forces, got shape {pr.shape}")
        if pr.max() > 0:
            pr = pr / pr.max()
            w_prior = np.where(pad_of >= 0, pr[np.maximum(pad_of, 0)], 0.0)
    axis = object_axis(layout)
    axial = np.abs((pts - np.asarray(layout.torque_origin, dtype=np.float64)) @ axis)
    centred = np.exp(-axial / centre_scale)  # contacts near the object's middle along its axis
    ws = _workspace(hand, workspace_samples, seed, workspace_spread)
    pre = hand.posture("pre_grasp") if "pre_grasp" in hand.postures else 0.5 * (hand.lower + hand.upper)
    pre_tips = hand.fingertip_positions(pre)
    limit = np.asarray(hand.torque_limit, dtype=np.float64) * np.ones(hand.n_joints)
    r_tip = float(hand.tip_radius)
    centre = np.asarray(layout.torque_origin, dtype=np.float64)
    cage_pos, cage_rot = cage_frame(hand)
    align = _align(object_axis(layout), np.array([0.0, 0.0, 1.0]))
    candidates = []
    for ia in range(angles):
        rot = cage_rot @ _rot_z(2 * np.pi * ia / angles) @ align
        for da in axial_offsets:
            for dx in offsets:
                for dy in offsets:
                    shift = cage_rot @ np.array([dx, dy, da])
                    pos = cage_pos + shift - rot @ centre
                    candidates.append((ia, da, dx, dy, rot, pos))
    scored = []
    for ia, da, dx, dy, rot, pos in candidates:
        wp = pts @ rot.T + pos
        wn = nrm @ rot.T
        tip_targets = wp + r_tip * wn
        choice: list[int] = []
        options: list[tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.float64], NDArray[np.float64]]] = []
        samples: list[int] = []
        values: list[float] = []
        caps: list[float] = []
        ok = True
        for j in range(hand.n_fingers):
            dist, idx = ws.trees[j].query(tip_targets, distance_upper_bound=reach_tol)
            good = np.isfinite(dist)
            if not good.any():
                ok = False
                break
            cand = np.flatnonzero(good)
            s_idx = idx[cand]
            good_margin = ws.margin[s_idx, j] >= joint_margin
            cand, s_idx = cand[good_margin], s_idx[good_margin]
            if len(cand) == 0:
                ok = False
                break
            jt = ws.jac[s_idx, j]  # (C, 3, n)
            tau_per_n = np.abs(np.einsum("ckn,ck->cn", jt, -wn[cand]))  # torque per newton inward
            with np.errstate(divide="ignore"):
                cap = np.min(np.where(tau_per_n > 1e-9, limit / np.maximum(tau_per_n, 1e-12), np.inf), axis=1)
            closing = np.linalg.norm(tip_targets[cand] - pre_tips[j], axis=1)  # tip travel from pre-grasp
            value = (
                np.minimum(cap / force_scale, 1.0)
                + prior_weight * w_prior[cand]
                + travel_weight * np.exp(-closing / travel_scale)
                + centre_weight * centred[cand]
            )
            for prev in choice:  # tips at least two radii apart
                value = np.where(np.linalg.norm(pts[cand] - pts[prev], axis=1) < 2.2 * r_tip, -np.inf, value)
            k = int(np.argmax(value))
            if not np.isfinite(value[k]):
                ok = False
                break
            keep = value >= value[k] - balance_slack
            options.append((cand[keep], s_idx[keep], value[keep], cap[keep]))
            choice.append(int(cand[k]))
            samples.append(int(s_idx[k]))
            values.append(float(value[k]))
            caps.append(float(cap[k]))
        if not ok:
            continue
        if balance_passes:
            choice, samples, values, caps = _balance(
                choice, samples, values, caps, options, pts, nrm, r_tip, centre, float(layout.radius), balance_passes
            )
        resid = _balance_residual(-nrm[choice])
        if resid > 0.1:
            continue
        scored.append((min(values) + 0.1 * float(np.mean(values)), ia, da, dx, dy, rot, pos, choice, caps, samples))
    if not scored:
        raise InfeasibleTargetError(
            f"robot {hand.name!r}: no placement of {layout.name!r} in the hand's grasp cage gives every fingertip a "
            f"reachable contact that balances ({len(candidates)} poses tried); check [grasp] cage_pos / cage_rpy"
        )
    scored.sort(key=lambda item: -item[0])
    # diversify: the best pose of every rotation about the axis first, then the second best, ...
    rank: dict[int, int] = {}
    order = []
    for item in scored:
        rank[item[1]] = rank.get(item[1], -1) + 1
        order.append((rank[item[1]], -item[0], len(order)))
    scored = [scored[k] for _, _, k in sorted(order)]
    failures: list[str] = []
    valid: list[tuple[float, Placement]] = []
    for score, ia, da, dx, dy, rot, pos, choice, caps, samples in scored[:verify]:
        sensors = tuple(
            layout.names[pad_of[c]] if pad_of[c] >= 0 and c >= len(pts) - len(pads) else None for c in choice
        )
        cs = ContactSet(tuple(hand.fingertips), sensors, pts[choice], -nrm[choice])
        quat = _matrix_to_quat(rot)
        scene = build_scene(hand, layout, fixture="fixed", object_pose=(pos, quat))
        try:
            q_seed = ws.q[samples[0]].copy()
            for j, smp in enumerate(samples):
                cols = hand.finger_joints[j]
                q_seed[cols] = ws.q[smp][cols]
            grasp_posture(hand, scene, contact_specs(hand, cs), extra_starts=[q_seed], restarts=3)
        except InfeasibleTargetError as exc:
            failures.append(str(exc)[:160])
            continue
        info = {
            "candidates": len(candidates),
            "balanced_candidates": len(scored),
            "score": float(score),
            "rotation_about_axis_deg": float(360.0 * ia / angles),
            "shift_m": [float(dx), float(dy), float(da)],
            "capacity_n": dict(zip(hand.fingers, caps, strict=True)),
            "where": {f: surface.describe(p) for f, p in zip(hand.fingers, pts[choice], strict=True)},
        }
        placement = Placement(pos, quat, cs, info)
        object.__setattr__(placement, "_scene", scene)
        if score_fn is None:
            return placement
        fit = float(score_fn(cs, scene))
        info["demo_score"] = fit
        valid.append((fit, placement))
        if len(valid) >= evaluate:
            break
    if valid:
        best = min(range(len(valid)), key=lambda k: (valid[k][0], k))
        valid[best][1].info["demo_scores"] = [v[0] for v in valid]
        return valid[best][1]
    raise InfeasibleTargetError(
        f"robot {hand.name!r}: none of the {min(verify, len(scored))} best placements of {layout.name!r} passed the "
        f"MuJoCo grasp check (e.g. {failures[:2]})"
    )
