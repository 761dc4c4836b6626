"""A PLY's ``range_grid``: a laser scanner's range image (the Stanford range data's format).

Such a PLY holds its vertices (``x, y, z``, metres) and a ``range_grid`` element of
``num_rows x num_cols`` cells (the header's ``obj_info num_cols`` and ``num_rows``), in rows,
each a list of the vertex indices seen at that cell: none (no return) or one.

The scanner (a Cyberware 3030, say) is orthographic along its sweep and perspective along its
stripe, and its rows are further apart than its columns (0.5 mm and about 0.73 mm on the
bunny), so its grid is not a grid of one pixel size. It is read as the surface it is: the
cells' triangles (two per square of four neighbouring cells that all saw the surface, each
edge at most :data:`MAX_EDGE_FACTOR` times the grid's median edge, so that no triangle spans
a depth jump or a hole) are rendered onto an orthographic :class:`RangeScan` looking along
-z of the file's frame (the scanner's side: on the bunny its rays meet at z = +1.1 m). The
pixel size is the larger of the median vertex spacings along the rows and along the columns
(the scanner resolves no finer), and every pixel's point lies within the triangle of the
vertices around it: on the scanned surface, never across a hole.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from preshape.arrays import FloatArray, IntArray
from preshape.errors import SensingError
from preshape.files import MAX_ELEMENTS
from preshape.sensing.cloudfile import check_vertices, ply_header, read_plydata
from preshape.sensing.scan import RangeScan, grid_shape

#: Longest triangle edge, in median grid edges, rendered as surface.
MAX_EDGE_FACTOR = 4.0
#: The sensor's origin sits this far (m) in front of the nearest vertex.
STANDOFF = 0.01
#: Bound of a range_grid's counts and indices (a PLY's int).
_MAX_INDEX = 2.0**31
#: The scanner looks along -z of the file: its frame S has x_S = x, y_S = -y, z_S = -z.
_FILE_FROM_SENSOR = np.diag([1.0, -1.0, -1.0])


def has_range_grid(header: Any) -> bool:
    """Whether a PLY header (plyfile's) declares a non-empty ``range_grid``."""
    return any(e.name == "range_grid" and e.count > 0 for e in header.elements)


def read_range_grid(
    path: str | Path,
    *,
    T_world_file: FloatArray | None = None,
    view_id: int = 0,
    max_elements: int = MAX_ELEMENTS,
) -> RangeScan:
    """The range view of a PLY with a ``range_grid`` (see the module), its file's frame placed
    in the world by ``T_world_file`` (4, 4; default the identity)."""
    points, grid = read_grid(path, max_elements=max_elements)
    T_file_sensor, depth, pixel, origin = render_grid(path, points, grid)
    T = T_file_sensor if T_world_file is None else T_world_file @ T_file_sensor
    try:
        return RangeScan(
            depth=depth, T_world_sensor=T, pixel_size=pixel, origin=origin, view_id=view_id
        )
    except SensingError as error:
        raise SensingError(f"{path}: {error}") from None


def read_grid(path: str | Path, *, max_elements: int = MAX_ELEMENTS) -> tuple[FloatArray, IntArray]:
    """The vertices (N, 3) m of a range-grid PLY and its grid (H, W) int: the vertex index
    seen at each cell, -1 where none."""
    header = ply_header(path, max_elements=max_elements)
    names = {e.name: e for e in header.elements}
    if "vertex" not in names or not has_range_grid(header):
        raise SensingError(
            f"{path}: a range-grid PLY needs 'vertex' and 'range_grid' elements; a point cloud "
            "without its grid is not a range view"
        )
    info = dict(line.split(maxsplit=1) for line in header.obj_info if len(line.split()) == 2)
    try:
        cols, rows = int(info["num_cols"]), int(info["num_rows"])
    except (KeyError, ValueError):
        raise SensingError(
            f"{path}: a range_grid needs 'obj_info num_cols N' and 'obj_info num_rows N' "
            "in the header"
        ) from None
    cells = names["range_grid"].count
    if cols < 1 or rows < 1 or rows * cols != cells:
        raise SensingError(
            f"{path}: range_grid has {cells} cells, num_rows x num_cols is {rows} x {cols}"
        )
    grid_property = names["range_grid"].properties
    vertex_names = [p.name for p in names["vertex"].properties]
    if [p.name for p in grid_property] != ["vertex_indices"] or not hasattr(
        grid_property[0], "len_dtype"
    ):
        raise SensingError(f"{path}: range_grid must have one list property, vertex_indices")
    missing = [axis for axis in "xyz" if axis not in vertex_names]
    if missing:
        raise SensingError(f"{path}: PLY vertices lack {', '.join(missing)}; accepted: x, y, z")
    scalar = all(not hasattr(p, "len_dtype") for e in header.elements if e.name != "range_grid"
                 for p in e.properties)  # fmt: skip
    if header.text and scalar:
        tables, counts, indices = _ascii(path, header)
        vertices = tables["vertex"]
        points = np.column_stack([vertices[:, vertex_names.index(a)] for a in "xyz"])
    else:
        data = read_plydata(path, max_elements=max_elements)
        points = np.column_stack([np.asarray(data["vertex"][a], dtype=np.float64) for a in "xyz"])
        lists = data["range_grid"]["vertex_indices"]
        counts = np.fromiter(map(len, lists), dtype=np.int64, count=len(lists))
        indices = np.concatenate([np.zeros(0, np.int64), *(np.asarray(x, np.int64) for x in lists)])
    if np.any(counts > 1):
        raise SensingError(
            f"{path}: a range_grid cell lists {int(counts.max())} vertices; accepted: 0 or 1"
        )
    if len(indices) and (indices.min() < 0 or indices.max() >= len(points)):
        raise SensingError(
            f"{path}: range_grid names vertex {int(indices.max())}; accepted: 0 to "
            f"{len(points) - 1}"
        )
    check_vertices(path, points)
    grid = np.full(cells, -1, dtype=np.int64)
    grid[counts == 1] = indices
    return points, grid.reshape(rows, cols)


def _ascii(path: str | Path, header: Any) -> tuple[dict[str, FloatArray], IntArray, IntArray]:
    """The scalar elements' tables, and the range_grid's per-cell counts and vertex indices, of
    an ascii PLY, one row a line. plyfile reads a list element a row at a time in Python, some
    seconds for a 512 x 400 grid; here every line's values are found at once."""
    raw = Path(path).read_bytes()
    body = memoryview(raw)[raw.index(b"\n", raw.index(b"end_header")) + 1 :]
    codes = np.frombuffer(body, dtype=np.uint8)
    blank = np.isin(codes, np.frombuffer(b" \t\r\n\x0b\x0c", dtype=np.uint8))
    starts = ~blank & np.concatenate([[True], blank[:-1]])
    newline = codes == ord("\n")
    line_of_value = (np.cumsum(newline) - newline)[starts]
    words = bytes(body).split()
    tables: dict[str, FloatArray] = {}
    counts = indices = np.zeros(0, dtype=np.int64)
    first_line = 0
    for element in header.elements:
        lines = slice(first_line, first_line + element.count)
        first_line += element.count
        lo, hi = np.searchsorted(line_of_value, [lines.start, lines.stop])
        per_line = np.bincount(line_of_value[lo:hi] - lines.start, minlength=element.count)
        try:
            values = np.array(words[lo:hi], dtype=np.float64)
        except ValueError:
            raise SensingError(f"{path}: the '{element.name}' rows are not numbers") from None
        if element.name == "range_grid":
            if not np.all((values == np.round(values)) & (np.abs(values) < _MAX_INDEX)):
                raise SensingError(
                    f"{path}: the range_grid holds a value that is not a vertex index or count"
                )
            whole = values.astype(np.int64)
            firsts = np.concatenate([[0], np.cumsum(per_line)[:-1]])
            ok = per_line > 0
            if ok.all():
                counts = whole[firsts]
                ok = counts == per_line - 1
            if not ok.all():
                bad = int(np.argmin(ok))
                raise SensingError(
                    f"{path}: range_grid row {bad} (data line {lines.start + bad + 1}) is not "
                    "a count and that many vertex indices"
                )
            listed = np.ones(len(values), dtype=bool)
            listed[firsts] = False
            indices = whole[listed]
        else:
            width = len(element.properties)
            if np.any(per_line != width):
                bad = int(np.argmax(per_line != width))
                raise SensingError(
                    f"{path}: '{element.name}' row {bad} holds {per_line[bad]} values, its "
                    f"{width} properties need {width}"
                )
            tables[element.name] = values.reshape(element.count, width)
    return tables, counts, indices


def render_grid(
    path: str | Path, points: FloatArray, grid: IntArray
) -> tuple[FloatArray, FloatArray, float, FloatArray]:
    """The grid's surface seen along -z of the file: ``T_file_sensor`` (4, 4), the depth
    (H', W') m (NaN where no surface), the pixel size (m) and the grid's origin (2,) m."""
    valid = grid >= 0
    if valid.sum() < 3:
        raise SensingError(f"{path}: range_grid sees fewer than 3 vertices")
    T = np.eye(4)
    T[:3, :3] = _FILE_FROM_SENSOR
    T[2, 3] = float(points[grid[valid], 2].max()) + STANDOFF
    local = (points - T[:3, 3]) @ T[:3, :3]  # the vertices in the sensor frame
    a, b, c, d = grid[:-1, :-1], grid[:-1, 1:], grid[1:, :-1], grid[1:, 1:]
    faces = np.concatenate([np.stack([a, c, b], -1), np.stack([b, c, d], -1)]).reshape(-1, 3)
    faces = faces[np.all(faces >= 0, axis=1)]
    if len(faces) == 0:
        raise SensingError(f"{path}: range_grid has no square of four cells that all saw it")
    # The scanner resolves no finer than its coarser axis: a finer pixel would only
    # interpolate, and hide the depth noise segmentation estimates from the data.
    pixel = max(_median_step(path, local, grid, axis) for axis in (0, 1))
    if not pixel > 0:
        raise SensingError(f"{path}: neighbouring range_grid vertices lie on each other")
    edges = np.linalg.norm(local[faces] - local[np.roll(faces, 1, axis=1)], axis=-1)
    faces = faces[np.all(edges <= MAX_EDGE_FACTOR * float(np.median(edges)), axis=1)]
    used = local[np.unique(faces)]
    origin = used[:, :2].min(axis=0)
    h, w = grid_shape(used[:, :2].max(axis=0) - origin, pixel, what=f"{path}'s range view")
    rows, cols = np.mgrid[0:h, 0:w].reshape(2, -1)
    rays = np.column_stack([origin[0] + cols * pixel, origin[1] + rows * pixel, np.zeros(h * w)])
    mesh = trimesh.Trimesh(local, faces, process=False)
    hits, ray, _ = mesh.ray.intersects_location(
        rays, np.broadcast_to([0.0, 0.0, 1.0], rays.shape), multiple_hits=False
    )
    depth = np.full(h * w, np.inf)
    np.minimum.at(depth, ray, hits[:, 2])
    depth[~np.isfinite(depth)] = np.nan
    return T, depth.reshape(h, w), pixel, origin


def _median_step(path: str | Path, local: FloatArray, grid: IntArray, axis: int) -> float:
    """The median distance (m) across the rays between neighbouring vertices along ``axis``."""
    here = np.take(grid, np.arange(grid.shape[axis] - 1), axis=axis)
    there = np.take(grid, np.arange(1, grid.shape[axis]), axis=axis)
    both = (here >= 0) & (there >= 0)
    if not both.any():
        raise SensingError(
            f"{path}: range_grid has no two neighbouring cells that both saw the surface"
        )
    steps = np.linalg.norm(local[here[both], :2] - local[there[both], :2], axis=1)
    return float(np.median(steps))
