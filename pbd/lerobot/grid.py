"""Which cell of a dataset's pressure feature each sensor of a layout reads.

A third-party tactile dataset stores a glove or skin as one feature per frame, a vector
(shape ``[n]``) or a grid (e.g. ``[16, 16]``). The layout (``--layout L.json``) says where the
sensors are; the cells are matched to its sensors by the first rule that applies:

1. **by name**: the feature's ``names`` is a flat list with one name per cell (row-major) that
   contains every sensor name -> each sensor reads the cell of its name;
2. **by grid position**: every sensor is named ``r<row>c<col>`` (0-based, e.g. ``r3c12``) and the
   feature is 2-D -> sensor ``r3c12`` reads cell ``[3, 12]``;
3. **in order**: the layout has exactly as many sensors as the feature has cells -> sensor ``j``
   reads cell ``j`` in row-major (C) order, i.e. ``[j // W, j % W]`` of an ``H x W`` grid.

Cells that no sensor reads are dropped. Two sensors may not read one cell.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pbd.errors import LayoutError
from pbd.sensing.layout import SensorLayout

__all__ = ["grid_sensor_cells"]

_CELL = re.compile(r"^r(\d+)c(\d+)$")


def grid_sensor_cells(
    layout: SensorLayout, shape: tuple[int, ...], names: Any = None, where: str = "feature"
) -> NDArray[np.intp]:
    """Flat (row-major) cell index (N,) of each of the layout's N sensors in a feature of ``shape``.

    Parameters
    ----------
    layout : SensorLayout
        The sensors to read.
    shape : tuple of int
        The feature's per-frame shape, e.g. ``(16, 16)`` or ``(360,)``.
    names : list of str, optional
        The feature's ``names`` from ``info.json`` (used by rule 1 when it names every cell).
    where : str
        The feature (and dataset) in error messages.

    Raises
    ------
    LayoutError
        No rule maps the layout onto the feature, a named cell lies outside the grid, or two
        sensors read the same cell.
    """
    n_cells = int(np.prod(shape, dtype=np.int64))
    sensors = layout.names
    if isinstance(names, list) and len(names) == n_cells and all(isinstance(x, str) for x in names):
        pos = {nm: i for i, nm in enumerate(names)}
        if all(s in pos for s in sensors):
            return np.array([pos[s] for s in sensors], dtype=np.intp)
    matches = [_CELL.match(s) for s in sensors]
    if len(shape) == 2 and all(m is not None for m in matches):
        rc = np.array([[int(m.group(1)), int(m.group(2))] for m in matches if m is not None])
        bad = np.flatnonzero((rc[:, 0] >= shape[0]) | (rc[:, 1] >= shape[1]))
        if bad.size:
            raise LayoutError(
                f"{where}: sensor {sensors[bad[0]]!r} names a cell outside the {shape[0]}x{shape[1]} grid "
                f"(rows 0..{shape[0] - 1}, columns 0..{shape[1] - 1})"
            )
        cells = rc[:, 0] * shape[1] + rc[:, 1]
    elif layout.n_sensors == n_cells:
        cells = np.arange(n_cells)
    else:
        raise LayoutError(
            f"{where}: cannot map layout {layout.name!r} ({layout.n_sensors} sensors) onto a feature of shape "
            f"{list(shape)} ({n_cells} cells): name the sensors after the feature's names, or 'r<row>c<col>' for "
            f"a grid cell, or give exactly {n_cells} sensors in row-major order (docs/lerobot.md)"
        )
    uniq, counts = np.unique(cells, return_counts=True)
    if (counts > 1).any():
        dup = np.flatnonzero(cells == uniq[counts > 1][0])
        cell = tuple(int(x) for x in np.unravel_index(int(cells[dup[0]]), shape))
        raise LayoutError(
            f"{where}: sensors {sensors[dup[0]]!r} and {sensors[dup[1]]!r} read the same cell "
            f"{list(cell)}; each cell is read by one sensor at most"
        )
    return cells.astype(np.intp)
