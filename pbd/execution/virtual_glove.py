r"""The virtual glove: what Faria's tactile glove would read on the robot hand.

For the prism the sensors sit on the object (MuJoCo touch sensors on the replica's pads); for the
glove they sit on the HAND. So the simulated hand wears a glove: at the demo's rate, the normal
contact forces between the hand's links and the mug become 8-bit readings of the glove's 360
elements, and the execution log has the glove's layout and readings like the demo. The tactile
classifier fitted on the demo re-segments it (the round trip).

From contact forces to readings, per frame:

1. **link forces**: :math:`F_l` [N], the sum of the normal forces of the contacts between the
   collision geoms of hand link ``l`` and the mug (elliptic cones: the normal component of the
   contact's ``efc_force``), for every link of the robot config's ``[regions]`` map
   (glove region -> link). Contacts of links outside the map are not sensed.
2. **region forces** :math:`F_r` (robot scale). The tactile targets put a finger's whole force
   on its fingertip (the sum over the finger's active regions, :func:`pbd.targets.tactile.
   fingertip_region_forces`). The glove inverts that: a finger's force :math:`F_j = \sum_{l \in
   j} F_l` (all the finger's mapped links) is split over the finger's regions in proportion
   :math:`w_r` to the region forces of the primitive being executed (``split="pattern"``, the
   default: the human's force distribution over the phalanges, which one robot fingertip stands
   in for), :math:`F_r = F_j\,w_r / \sum_{r' \in j} w_{r'}`. When the primitive gives the finger
   no force (a noncontact primitive, a finger it does not use) or with ``split="link"``, each
   link's force is split equally among the regions mapped to it (several regions may share a
   link: the little finger's regions use the ring finger's links on Allegro). Regions without a
   finger (the palm) always read their own link.
3. **human scale**: :math:`F_r / s` with :math:`s` the human force scale of the targets
   (:mod:`pbd.targets.glove`; 1 if the targets have none; times a primitive's own
   ``extra["force_scale"]`` if the tactile targets scaled it).
4. **raw counts**: every element ``j`` of region ``r`` reads the same count :math:`h_r`, the
   inverse of the layout's calibration :math:`F = \sum_{j \in r} (g_j h_r + o_j)`:
   :math:`h_r = (F_r/s - \sum_j o_j) / \sum_j g_j` (sums for ``region_force="total"``, the
   targets' default; means for "mean"), then clipped to ``[0, saturation]`` and
   rounded to an integer (8-bit quantisation). So the region mean (eq. 5.3) is :math:`h_r`, and
   a region force the targets computed from a region mean maps back to that mean.

Cost: one pass over the active contacts and a (R,) -> (N,) gather per frame (measurements:
docs/glove_execution.md, "Cost of a read").
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from pbd.errors import LayoutError, unknown_choice

if TYPE_CHECKING:
    from pbd.primitives import Primitive, PrimitiveSequence
    from pbd.robot import Scene
    from pbd.sensing import SensorLayout
    from pbd.targets import ForceTargets

__all__ = ["SPLITS", "VirtualGlove", "make_virtual_glove", "region_weights"]

SPLITS = ("pattern", "link")


def _region_gains(layout: SensorLayout, region_force: str) -> tuple[dict[str, float], dict[str, float]]:
    """The targets' region gain [N/count] and offset [N] (:func:`pbd.targets.tactile.region_gains`)."""
    from pbd.targets.tactile import region_gains

    if "region_force" in inspect.signature(region_gains).parameters:
        return region_gains(layout, region_force)
    if region_force != "total":
        raise LayoutError(unknown_choice("region_force", region_force, ("total",), where="this version of pbd.targets"))
    return region_gains(layout)


def region_weights(primitive: Primitive | None, layout: SensorLayout, region_force: str = "total") -> dict[str, float]:
    """Force [N] (human scale) of each active region of a tactile primitive, as the targets compute it.

    ``max(0, mean_r * gain_r + offset_r)`` for regions at LowActive/HighActive (or, without
    levels, mean > 10 counts), gain and offset of ``region_force`` ("total": the sums over the
    region's elements, "mean": their means); empty for a noncontact primitive.
    """
    from pbd.targets.tactile import ACTIVE_LEVELS

    if primitive is None or primitive.kind != "tactile":
        return {}
    levels = primitive.region_levels or {}
    means = primitive.region_means or {}
    gains, offsets = _region_gains(layout, region_force)
    out = {}
    for region in dict.fromkeys([*levels, *means]):
        active = levels.get(region) in ACTIVE_LEVELS if levels else float(means.get(region, 0.0)) > 10.0
        if active and region in gains:
            out[region] = max(0.0, float(means.get(region, 0.0)) * gains[region] + offsets[region])
    return out


class VirtualGlove:
    """The glove of ``layout`` worn by the hand of ``scene`` (module docstring).

    Parameters
    ----------
    scene : pbd.robot.Scene
        Built with the glove layout (the mug is the object).
    sequence : PrimitiveSequence, optional
        The demo's primitives (region means: the split pattern of each primitive).
    force_scale : float or mapping of primitive id -> float
        Human force scale ``s`` (robot force = s × human force); a mapping gives each primitive its
        own (others, and no primitive, use ``default_scale``).
    default_scale : float
        Scale of primitives ``force_scale`` does not list.
    region_force : {"total", "mean"}
        Region intensity <-> force as in the targets (:func:`pbd.targets.tactile.region_gains`).
    split : {"pattern", "link"}
        How a finger's force is shared among its regions.

    Attributes
    ----------
    regions : tuple of str, (R,)
    force_convention : str
        ``region_force`` ("total" or "mean").
    link_force : ndarray (L,) [N]
        Normal force on each mapped link at the last :meth:`read`.
    region_force : ndarray (R,) [N]
        Robot-scale region forces of the last read.
    """

    def __init__(
        self,
        scene: Scene,
        sequence: PrimitiveSequence | None = None,
        *,
        force_scale: float | Mapping[int, float] = 1.0,
        default_scale: float = 1.0,
        region_force: str = "total",
        split: str = "pattern",
    ) -> None:
        from pbd.targets.tactile import region_fingers

        if split not in SPLITS:
            raise LayoutError(unknown_choice("glove split", split, SPLITS))
        if isinstance(force_scale, Mapping):
            scales = {int(k): float(v) for k, v in force_scale.items()}
        else:
            scales, default_scale = {}, float(force_scale)
        for value in (*scales.values(), default_scale):
            if not (np.isfinite(value) and value > 0):
                raise LayoutError(f"glove force scales must be positive numbers, got {value!r}")
        layout, hand, m = scene.layout, scene.hand, scene.model
        self.layout, self.split, self.force_convention = layout, split, region_force
        self.scales, self.default_scale = scales, float(default_scale)
        self.model, self.data = m, scene.data
        idx = layout.region_indices()
        mapped = {r: hand.regions[r] for r in idx if r in hand.regions}  # any spelling of a vocabulary region
        missing = [r for r in layout.region_names if r not in mapped]
        if missing:
            raise LayoutError(
                f"robot {hand.name!r}: glove regions {missing} have no link in the robot config's [regions] map; "
                f"mapped: {sorted(mapped)}"
            )
        self.regions: tuple[str, ...] = tuple(layout.region_names)
        gains, offsets = _region_gains(layout, region_force)
        self._gain = np.array([gains[r] for r in self.regions])
        self._offset = np.array([offsets[r] for r in self.regions])
        if np.any(self._gain <= 0):
            raise LayoutError(f"layout {layout.name!r}: every region needs a positive calibration gain")
        self.links: tuple[str, ...] = tuple(dict.fromkeys(mapped[r] for r in self.regions))
        link_ix = {link: i for i, link in enumerate(self.links)}
        self._region_link = np.array([link_ix[mapped[r]] for r in self.regions], dtype=np.intp)
        n_share = np.bincount(self._region_link, minlength=len(self.links)).astype(np.float64)
        self._link_share = 1.0 / n_share[self._region_link]  # equal split of a shared link
        fingers = region_fingers(hand)
        self._region_finger = np.array([-1 if fingers.get(r) is None else fingers[r] for r in self.regions])
        self.n_fingers = hand.n_fingers
        self._finger_masks = [self._region_finger == j for j in range(self.n_fingers)]
        self._finger_links = [np.unique(self._region_link[mk]) for mk in self._finger_masks]
        # geom -> mapped link index; mug geoms (not its support feet)
        geom_link = np.full(m.ngeom, -1, dtype=np.intp)
        for link, i in link_ix.items():
            try:
                bid = m.body(link).id
            except KeyError as exc:
                raise LayoutError(f"robot {hand.name!r}: region link {link!r} is not a body of the scene") from exc
            geom_link[(m.geom_bodyid == bid) & (m.geom_contype != 0)] = i
        is_mug = np.zeros(m.ngeom, dtype=bool)
        for g in scene.replica.geoms:
            if "foot" not in g:
                is_mug[m.geom(g).id] = True
        self._pair: dict[tuple[int, int], int] = {}
        for g_link in np.flatnonzero(geom_link >= 0):
            for g_obj in np.flatnonzero(is_mug):
                self._pair[(int(g_link), int(g_obj))] = int(geom_link[g_link])
                self._pair[(int(g_obj), int(g_link))] = int(geom_link[g_link])
        # element gather: element j reads its region's count
        elem_region = np.zeros(layout.n_sensors, dtype=np.intp)
        for k, r in enumerate(self.regions):
            elem_region[idx[r]] = k
        self._elem_region = elem_region
        self._sat = float(layout.saturation) if layout.saturation else np.inf
        self._weights: dict[int, NDArray[np.float64]] = {}
        if sequence is not None:
            for p in sequence.primitives:
                w = region_weights(p, layout, region_force)
                self._weights[int(p.id)] = np.array([w.get(r, 0.0) for r in self.regions])
        self.link_force = np.zeros(len(self.links))
        self.region_force = np.zeros(len(self.regions))

    def link_forces(self) -> NDArray[np.float64]:
        """Normal force (L,) [N] on each mapped link from the current contacts (after a step/forward)."""
        d = self.data
        out = self.link_force
        out.fill(0.0)
        ncon = d.ncon
        if not ncon:
            return out
        geom = d.contact.geom.tolist()
        adr = d.contact.efc_address.tolist()
        efc = d.efc_force
        pair = self._pair
        for i in range(ncon):
            link = pair.get((geom[i][0], geom[i][1]))
            if link is not None and adr[i] >= 0:
                out[link] += max(0.0, float(efc[adr[i]]))
        return out

    def region_forces(
        self, primitive: int | None, link_force: NDArray[np.float64] | None = None
    ) -> NDArray[np.float64]:
        """Robot-scale force (R,) [N] of every region for the primitive being executed (module docstring).

        ``link_force`` (L,) [N] in :attr:`links` order; default :meth:`link_forces` of the current contacts.
        """
        lf = self.link_forces() if link_force is None else np.asarray(link_force, dtype=np.float64)
        rf = self.region_force
        np.multiply(lf[self._region_link], self._link_share, out=rf)  # "link" split
        if self.split == "pattern" and primitive is not None:
            w = self._weights.get(int(primitive))
            if w is not None:
                for mk, links in zip(self._finger_masks, self._finger_links, strict=True):
                    wj = w[mk]
                    total_w = float(wj.sum())
                    if total_w <= 0.0:
                        continue
                    rf[mk] = float(lf[links].sum()) * wj / total_w
        return rf

    def scale_of(self, primitive: int | None) -> float:
        """Human force scale of ``primitive`` (robot force / human force)."""
        return self.default_scale if primitive is None else self.scales.get(int(primitive), self.default_scale)

    def counts(self, region_force: NDArray[np.float64], scale: float = 1.0) -> NDArray[np.float64]:
        """Region counts (R,) of robot-scale region forces (R,) [N].

        The inverse calibration at the human scale (÷ ``scale``), clipped to [0, saturation] and rounded.
        """
        h = (region_force / scale - self._offset) / self._gain
        return np.rint(np.clip(h, 0.0, self._sat))

    def read(self, primitive: int | None = None) -> NDArray[np.float64]:
        """Raw readings (N,) [counts] of the glove's elements, layout order, while ``primitive`` executes."""
        return self.counts(self.region_forces(primitive), self.scale_of(primitive))[self._elem_region]

    def describe(self) -> dict[str, Any]:
        """JSON-able description (kept in the execution log's meta)."""
        return {
            "layout": self.layout.name,
            "split": self.split,
            "region_force": self.force_convention,
            "human_force_scale": self.default_scale,
            "primitive_force_scale": {str(k): v for k, v in self.scales.items()},
            "regions": {r: self.links[int(k)] for r, k in zip(self.regions, self._region_link, strict=True)},
        }


def make_virtual_glove(
    scene: Scene,
    sequence: PrimitiveSequence | None = None,
    targets: ForceTargets | None = None,
    *,
    split: str = "pattern",
) -> VirtualGlove | None:
    """The glove the hand of ``scene`` wears, or None when the scene's object carries the sensors.

    The human force scale of primitive p is the targets' ``params["human_force_scale"]`` (1 when
    absent) times ``extra["force_scale"]`` of p's targets (a per-primitive scale the tactile targets
    may apply, 1 when absent); the region force convention is ``params["region_force"]``
    (default "total").
    """
    from pbd.robot.mug import is_glove_layout
    from pbd.targets.glove import HUMAN_FORCE_SCALE_KEY

    if not is_glove_layout(scene.layout):
        return None
    params = getattr(targets, "params", None) or {}
    base = float(params.get(HUMAN_FORCE_SCALE_KEY, 1.0))
    scales: dict[int, float] = {}
    primitive_targets = (
        [targets.for_primitive(pid) for pid in getattr(targets, "ids", [])] if targets is not None else []
    )
    for pid, pt in zip(getattr(targets, "ids", []), primitive_targets, strict=True):
        if pt.kind == "tactile":
            per = float((pt.extra or {}).get("force_scale", 1.0))
            scales[int(pid)] = base * per if per > 0 else base
    return VirtualGlove(
        scene,
        sequence,
        force_scale=scales,
        default_scale=base,
        region_force=str(params.get("region_force", "total")),
        split=split,
    )
