"""The viewer layout of a pbd recording: a 3-D view beside the time series and the state lanes."""

from __future__ import annotations

from typing import Any

__all__ = ["make_blueprint"]


def make_blueprint(rr: Any, roots: set[str]) -> Any:
    """A ``rerun.blueprint.Blueprint`` showing the logged ``roots`` (entity prefixes such as "world", "sensors")."""
    rrb = rr.blueprint
    spatial = []
    if "world" in roots:
        spatial.append(rrb.Spatial3DView(origin="world", name="scene"))
    if "sensors" in roots:
        spatial.append(rrb.Spatial3DView(origin="sensors", name="sensors (layout frame)"))
    plots = []
    for origin, name in (
        ("robot/force", "contact forces [N]"),
        ("robot/tau", "joint torques [N m]"),
        ("features/cfi", "CFI [N]"),
        ("features/regions", "region means"),
    ):
        if origin in roots:
            plots.append(rrb.TimeSeriesView(origin=origin, name=name))
    if "labels" in roots:
        plots.append(rrb.StateTimelineView(origin="labels", name="labels"))
    columns = [rrb.Vertical(*part) for part in (spatial, plots) if part]
    return rrb.Blueprint(rrb.Horizontal(*columns), collapse_panels=False)
