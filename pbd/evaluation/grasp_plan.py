"""The report's placement and grasp-plan section: where the object was put, which finger touched
where, and every planned regrasp with its reason (from the targets' ``params``)."""

from __future__ import annotations

from typing import Any

__all__ = ["plan_markdown", "plan_summary"]


def plan_summary(targets: Any) -> dict[str, Any] | None:
    """``{"placement": {...}, "grasp_plan": {...}}`` from force targets (object or dict), or None."""
    if targets is None:
        return None
    params = targets.get("params") if isinstance(targets, dict) else getattr(targets, "params", None)
    params = params or {}
    placement, plan = params.get("placement"), params.get("grasp_plan")
    if not placement and not plan:
        return None
    out: dict[str, Any] = {}
    if placement:
        info = placement.get("info") or {}
        out["placement"] = {
            "pos": placement.get("pos"),
            "quat_wxyz": placement.get("quat_wxyz"),
            "kind": info.get("kind"),
            "rotation_about_axis_deg": info.get("rotation_about_axis_deg"),
            "shift_m": info.get("shift_m"),
            "where": info.get("where"),
        }
    if plan:
        out["grasp_plan"] = {
            "human_grasps": plan.get("human_grasps"),
            "grasps": plan.get("grasps"),
            "candidates": [c.get("contacts") for c in plan.get("candidates") or []],
            "n_regrasps": plan.get("n_regrasps"),
            "regrasps": [
                {k: r.get(k) for k in ("time_s", "from_primitive", "to_primitive", "reason")}
                for r in plan.get("regrasps") or []
            ],
        }
    return out


def plan_markdown(plan: dict[str, Any] | None) -> list[str]:
    """Markdown lines of :func:`plan_summary` (empty without a plan)."""
    if not plan:
        return []
    lines = ["## Placement and grasp plan", ""]
    pl = plan.get("placement")
    if pl:
        pos = ", ".join(f"{1e3 * float(v):.1f}" for v in pl.get("pos") or [])
        lines += [
            f"Object at ({pos}) mm, {pl.get('kind') or 'planned'}; rotation about its axis "
            f"{pl.get('rotation_about_axis_deg')}°, shift {pl.get('shift_m')} m.",
            "",
            "| finger | planned contact |",
            "|---|---|",
        ]
        lines += [f"| {f} | {w} |" for f, w in (pl.get("where") or {}).items()]
        lines.append("")
    gp = plan.get("grasp_plan")
    if gp:
        lines += [
            f"Human grasps (primitives): {gp.get('human_grasps')}; robot grasps (primitives): {gp.get('grasps')}; "
            f"**{gp.get('n_regrasps')} planned regrasps**.",
            "",
        ]
        cands = gp.get("candidates") or []
        for g, prims in (gp.get("grasps") or {}).items():
            if int(g) < len(cands):
                lines.append(f"- grasp {g} (primitives {prims}): contacts {', '.join(cands[int(g)])}")
        lines.append("")
        if gp.get("regrasps"):
            lines += ["| at [s] | from → to primitive | why |", "|---|---|---|"]
            lines += [
                f"| {float(r['time_s']):.2f} | {r['from_primitive']} → {r['to_primitive']} | {r['reason']} |"
                for r in gp["regrasps"]
            ]
            lines.append("")
    return lines
