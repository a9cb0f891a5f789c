"""VTK XML PolyData (.vtp) snapshots of particles and walls, and .pvd time collections.

Files follow the VTK XML format ("VTK File Formats", VTK User's Guide, PolyData with
``Verts``/``Lines``/``Polys`` cells), open in ParaView without plugins, and are written
atomically (temporary file in the same directory, then ``os.replace``), so a reader never
sees half a file. ``fmt="ascii"`` writes numbers as text (17 significant digits, exact
round trip); ``fmt="binary"`` writes inline base64 with a UInt64 byte-count header.

Particles: one vertex per sphere, point data ``radius`` (m), ``velocity`` (m/s),
``species`` (id), ``id`` and any extra arrays given. Show them in ParaView with the
Glyph filter (sphere, scale by ``radius``, scale factor 2: a glyph of unit size is a diameter).
Walls: each wall's polygons (plates, plane squares, mesh triangles) as ``Polys`` and the
rims of sieve apertures as ``Lines``, with cell data ``wall`` (its index in the WallSet).
"""

from __future__ import annotations

import base64
import os
from xml.sax.saxutils import quoteattr

import numpy as np

from simcore.errors import SimcoreInputError
from simcore.io.files import write_atomic

_FORMATS = ("ascii", "binary")
_VTK_TYPE = {np.dtype(np.float64): "Float64", np.dtype(np.int64): "Int64", np.dtype(np.uint8): "UInt8"}


def _atomic_write(path, text: str) -> str:
    return write_atomic(path, text, what="VTK output")


def _data_array(name, arr, fmt, components=1) -> str:
    arr = np.ascontiguousarray(arr)
    if arr.dtype.kind == "f":
        arr = arr.astype(np.float64)
    elif arr.dtype.kind in "iub":
        arr = arr.astype(np.int64)
    else:
        raise SimcoreInputError(f"VTK array {name!r} has dtype {arr.dtype}: give numbers")
    attrs = f'type="{_VTK_TYPE[arr.dtype]}"'
    if name:
        attrs += f" Name={quoteattr(str(name))}"
    if components > 1:
        attrs += f' NumberOfComponents="{components}"'
    if fmt == "ascii":
        flat = arr.ravel()
        body = " ".join(f"{x:.17g}" for x in flat) if arr.dtype.kind == "f" else " ".join(map(str, flat.tolist()))
    else:
        raw = arr.astype(arr.dtype.newbyteorder("<"), copy=False).tobytes()
        body = base64.b64encode(np.uint64(len(raw)).tobytes() + raw).decode("ascii")
    return f'<DataArray {attrs} format="{fmt}">{body}</DataArray>'


def _cells(tag, offsets, connectivity, fmt) -> str:
    return (f"<{tag}>" + _data_array("connectivity", np.asarray(connectivity, np.int64), fmt)
            + _data_array("offsets", np.asarray(offsets, np.int64), fmt) + f"</{tag}>")


def _document(points, fmt, time, point_data="", cell_data="", verts=None, lines=None, polys=None) -> str:
    if fmt not in _FORMATS:
        raise SimcoreInputError(f"VTK format {fmt!r} is unknown: use 'ascii' or 'binary'")
    n_pts = points.shape[0]
    counts = {k: (0 if c is None else len(c[0])) for k, c in (("Verts", verts), ("Lines", lines), ("Polys", polys))}
    field = ""
    if time is not None:
        field = "<FieldData>" + _data_array("TimeValue", np.array([float(time)]), "ascii").replace(
            "<DataArray ", '<DataArray NumberOfTuples="1" ', 1) + "</FieldData>"
    parts = ['<?xml version="1.0"?>',
             '<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">',
             "<PolyData>", field,
             f'<Piece NumberOfPoints="{n_pts}" NumberOfVerts="{counts["Verts"]}" '
             f'NumberOfLines="{counts["Lines"]}" NumberOfStrips="0" NumberOfPolys="{counts["Polys"]}">',
             point_data, cell_data,
             "<Points>" + _data_array("Points", points, fmt, 3) + "</Points>"]
    for tag, cells in (("Verts", verts), ("Lines", lines), ("Polys", polys)):
        if cells is not None and len(cells[0]):
            parts.append(_cells(tag, cells[0], cells[1], fmt))
    parts += ["</Piece>", "</PolyData>", "</VTKFile>", ""]
    return "\n".join(p for p in parts if p)


def write_particles(path, pos, radius, vel=None, species=None, ids=None, point_data=None, time=None,
                    fmt="ascii") -> str:
    """Write spheres as a .vtp: pos (N, 3) m, radius (N) m, vel (N, 3) m/s, species and ids
    (N) ints; point_data: extra {name: (N) or (N, 3) array}; time (s) stored as TimeValue."""
    pos = np.asarray(pos, dtype=float).reshape(-1, 3)
    n = pos.shape[0]
    arrays: dict[str, np.ndarray] = {"radius": np.asarray(radius, dtype=float).reshape(-1)}
    if vel is not None:
        arrays["velocity"] = np.asarray(vel, dtype=float).reshape(-1, 3)
    if species is not None:
        arrays["species"] = np.asarray(species, dtype=np.int64).reshape(-1)
    if ids is not None:
        arrays["id"] = np.asarray(ids, dtype=np.int64).reshape(-1)
    for name, arr in (point_data or {}).items():
        if name in arrays:
            raise SimcoreInputError(f"VTK point data {name!r} clashes with a built-in array: rename it")
        arrays[name] = np.asarray(arr)
    body = []
    for name, arr in arrays.items():
        if arr.shape[0] != n or arr.ndim > 2 or (arr.ndim == 2 and arr.shape[1] != 3):
            raise SimcoreInputError(f"VTK point data {name!r} has shape {arr.shape}, expected ({n},) or ({n}, 3)")
        body.append(_data_array(name, arr, fmt, 3 if arr.ndim == 2 else 1))
    point_data = '<PointData Scalars="radius"' + (' Vectors="velocity"' if vel is not None else "") + ">" \
        + "".join(body) + "</PointData>"
    verts = (np.arange(1, n + 1), np.arange(n))
    return _atomic_write(path, _document(pos, fmt, time, point_data, verts=verts))


def write_state(path, state, time=None, fmt="ascii") -> str:
    """Write the active particles of a simcore ParticleState (with contact_force)."""
    n = int(state.n)
    a = np.flatnonzero(np.asarray(state.active[:n], dtype=bool))
    extra = {"omega": state.omega[a]}
    if getattr(state, "contact_force", None) is not None:
        extra["contact_force"] = state.contact_force[a]
    return write_particles(path, state.pos[a], state.radius[a], state.vel[a], state.species[a], state.ids[a],
                           extra, time, fmt)


def write_walls(path, wallset, time=0.0, fmt="ascii") -> str:
    """Write every wall of a simcore WallSet at time (s) (moving walls in their pose at t)."""
    points: list[np.ndarray] = []
    polys: list[list[int]] = [[], []]  # (offsets, connectivity), as VTK's <Polys>
    lines: list[list[int]] = [[], []]
    poly_wall: list[int] = []  # the wall of each polygon and line
    line_wall: list[int] = []
    count = 0
    for k, (wall_polys, wall_lines) in enumerate(wallset.world_outlines(time)):
        for group, dest, tags in ((wall_polys, polys, poly_wall), (wall_lines, lines, line_wall)):
            for loop in group:
                m = loop.shape[0]
                points.append(loop)
                dest[1].extend(range(count, count + m))
                dest[0].append(len(dest[1]))
                tags.append(k)
                count += m
    pts = np.vstack(points) if points else np.zeros((0, 3))
    # VTK orders cell data Verts, Lines, Polys (strips) within one piece
    cell_data = "<CellData Scalars=\"wall\">" + _data_array(
        "wall", np.asarray(line_wall + poly_wall, dtype=np.int64), fmt) + "</CellData>"
    return _atomic_write(path, _document(pts, fmt, time, cell_data=cell_data, lines=lines if lines[0] else None,
                                         polys=polys if polys[0] else None))


def write_pvd(path, entries) -> str:
    """A ParaView collection: entries [(time s, file name relative to the .pvd), ...]."""
    rows = "\n".join(f'<DataSet timestep="{float(t):.17g}" part="0" file={quoteattr(str(f))}/>' for t, f in entries)
    text = ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
            f"<Collection>\n{rows}\n</Collection>\n</VTKFile>\n")
    return _atomic_write(path, text)


class VtkSnapshots:
    """A sensor that writes particle (and wall) snapshots every ``every`` s into ``folder``.

    Files: ``{prefix}_particles_{k:05d}.vtp``, ``{prefix}_walls_{k:05d}.vtp`` and the
    collections ``{prefix}_particles.pvd`` / ``{prefix}_walls.pvd`` (open these in
    ParaView to play the run). ``walls``: a WallSet or a list of walls (materials are not
    needed for drawing).
    """

    def __init__(self, folder, every=0.01, prefix="run", walls=None, fmt="binary"):
        if not (float(every) > 0):
            raise SimcoreInputError(f"VtkSnapshots: every = {every!r} s must be > 0")
        if fmt not in _FORMATS:
            raise SimcoreInputError(f"VtkSnapshots: format {fmt!r} is unknown: use 'ascii' or 'binary'")
        os.makedirs(folder, exist_ok=True)
        self.folder, self.every, self.prefix, self.fmt = os.fspath(folder), float(every), str(prefix), fmt
        self.walls = walls
        self._next = None
        self.entries = []

    def _wallset(self):
        from simcore.walls import WallSet

        if self.walls is None or isinstance(self.walls, WallSet):
            return self.walls
        return WallSet(list(self.walls), lambda name: 0)

    def sample(self, t, state):
        t = float(t)
        if self._next is not None and t < self._next - 1e-9 * self.every:
            return None
        self._next = t + self.every
        k = len(self.entries)
        part = f"{self.prefix}_particles_{k:05d}.vtp"
        write_state(os.path.join(self.folder, part), state, t, self.fmt)
        wall = None
        ws = self._wallset()
        if ws is not None and len(ws):
            wall = f"{self.prefix}_walls_{k:05d}.vtp"
            write_walls(os.path.join(self.folder, wall), ws, t, self.fmt)
        self.entries.append((t, part, wall))
        write_pvd(os.path.join(self.folder, f"{self.prefix}_particles.pvd"), [(e[0], e[1]) for e in self.entries])
        if wall is not None:
            write_pvd(os.path.join(self.folder, f"{self.prefix}_walls.pvd"), [(e[0], e[2]) for e in self.entries])
        return None
