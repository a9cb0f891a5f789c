"""Walls: infinite planes, rectangular plates, triangle meshes (STL) and sieve plates.

Each wall is a thin Python class that validates its input and packs itself into one row
of the ``WallSet`` arrays that the engine's force kernel reads (docs/simcore_interfaces.md):
``kinds int64[W]``, ``params float64[W, WALL_NPARAM]``, ``tris float64[T, 9]``,
``tri_start int64[W + 1]``, ``material int64[W]``. The engine calls ``wall_contact`` per
(particle, wall); it returns the deepest contact only.

params row layout (SI units; columns 14..35 are the prescribed motion, a motion table's place in
``tris`` and the times the wall is in the run, see simcore.motion):

    kind 1 plane:   0..2 a point on the plane, 3..5 unit normal (the side particles live on)
    kind 2 plate:   0..2 centre, 3..5 half-edge vector u, 6..8 half-edge vector v (u . v = 0)
    kind 3 mesh:    0..2 bounding-sphere centre, 3 bounding-sphere radius (reference frame),
                    4 number of triangles T, 5 triangles per leaf, 6 leaves (a power of 2);
                    rows tri_lo..tri_lo+T-1 of ``tris`` are the triangles (x0 y0 z0 x1 y1 z1
                    x2 y2 z2, in Morton order), the rows after them the bounding boxes
                    (min xyz, max xyz, 0 0 0) of a complete binary tree over the leaves
    kind 4 sieve:   plate columns 0..8, 9 aperture shape (0 square, 1 round),
                    10 aperture size (side or diameter), 11 pitch (centre to centre, both
                    directions), 12..13 lattice offset along u and v from the centre

Geometry is in the wall's reference configuration; a moving wall maps the sphere centre
back into it (``motion.to_reference``), so a moving mesh is never re-meshed. Planes are
one-sided (a sphere whose centre is more than one radius behind the plane has tunnelled
and is ignored); plates, meshes and sieves are two-sided and of zero thickness.

A sieve plate is a plate with a periodic pattern of apertures that have real edges: the
solid is the plate minus the holes, and the closest solid point to a sphere over a hole is
on the hole's rim, so a sphere passes only if it fits (seed 000_02214a4d58b969bf.txt models
the openings as virtual boundaries instead). Apertures are drilled only where they lie
entirely inside the plate, leaving a solid margin at the edges.
"""

from __future__ import annotations

import math
import os

import numpy as np

from simcore.errors import SimcoreInputError
from simcore.motion import (
    MOTION_OFFSET,
    SCHEDULE_FROM,
    SCHEDULE_TABLE_FIRST,
    SCHEDULE_TABLE_ROWS,
    SCHEDULE_UNTIL,
    STATIC,
    Motion,
    TableMotion,
    _finite,
    _vec3,
)
from simcore.wall_kernels import (  # noqa: F401
    APERTURE_ROUND,
    APERTURE_SQUARE,
    KIND_MESH,
    KIND_PLANE,
    KIND_PLATE,
    KIND_SIEVE,
    WALL_NPARAM,
    closest_point_triangle,
    points_to_world,
    wall_contact,
)

_APERTURES = {"square": APERTURE_SQUARE, "round": APERTURE_ROUND}


def _motion(motion) -> Motion | TableMotion:
    if motion is None:
        return STATIC
    if not isinstance(motion, (Motion, TableMotion)):
        raise SimcoreInputError(f"motion {motion!r} is neither a simcore.motion.Motion nor a TableMotion")
    return motion


def _material(material):
    if isinstance(material, (bool, np.bool_)) or not isinstance(material, (str, int, np.integer)):
        raise SimcoreInputError(f"wall material {material!r} is neither a material name nor an index")
    if isinstance(material, (int, np.integer)) and material < 0:
        raise SimcoreInputError(f"wall material index {material} is negative")
    return material if isinstance(material, str) else int(material)


def _positive(value, what):
    x = _finite(value, what)
    if x <= 0.0:
        raise SimcoreInputError(f"{what} = {x!r} must be > 0")
    return x


class Wall:
    """Base: a kind code, a material (name or index), a prescribed motion and a name."""

    kind = 0

    def __init__(self, material="steel", motion: Motion | None = None, name: str | None = None):
        self.material = _material(material)
        self.motion = _motion(motion)
        self.name = name if name is not None else type(self).__name__.lower()

    def _geometry(self) -> np.ndarray:
        raise NotImplementedError

    def triangles(self) -> np.ndarray:
        """Triangles (T, 9) of a mesh wall, in the reference frame (m); empty otherwise."""
        return np.zeros((0, 9))

    def _geometry_rows(self) -> np.ndarray:
        return np.zeros((0, 9))

    def kernel_rows(self) -> np.ndarray:
        """This wall's rows of the WallSet ``tris`` array: geometry (a mesh's triangles, then
        its tree boxes), then the motion table if any."""
        return np.vstack([self._geometry_rows(), self.motion.rows()])

    def params_row(self, present=(-math.inf, math.inf)) -> np.ndarray:
        """The packed row; ``present``: (from, until) s, the times the wall is in the run."""
        row = np.zeros(WALL_NPARAM)
        geo = self._geometry()
        row[:geo.size] = geo
        o = MOTION_OFFSET
        row[o:o + 18] = self.motion.pack()
        row[o + SCHEDULE_TABLE_ROWS] = self.motion.rows().shape[0]
        row[o + SCHEDULE_TABLE_FIRST] = self._geometry_rows().shape[0]
        row[o + SCHEDULE_FROM], row[o + SCHEDULE_UNTIL] = present
        return row

    def outline(self) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """(polygons, polylines) in the reference frame, each an (M, 3) array (for VTK)."""
        raise NotImplementedError

    def contact(self, x, y, z, r, t=0.0):
        """``wall_contact`` for this wall alone (Python convenience; same kernel)."""
        tris = self.kernel_rows()
        return wall_contact(self.kind, self.params_row(), np.ascontiguousarray(tris, dtype=float),
                            0, tris.shape[0], float(t), float(x), float(y), float(z), float(r))

    def to_dict(self) -> dict:
        return {"kind": type(self).__name__, "name": self.name, "material": self.material,
                "motion": self.motion.to_dict()}


class Plane(Wall):
    """Infinite one-sided plane through ``point`` (m) with ``normal`` towards the particles.

    ``display_size`` (m) is only the side of the square drawn for it in VTK output.
    """

    kind = KIND_PLANE

    def __init__(self, point, normal, material="steel", motion=None, name=None, display_size=1.0):
        super().__init__(material, motion, name)
        self.point = _vec3(point, f"plane {self.name!r} point (m)")
        self.normal = _vec3(normal, f"plane {self.name!r} normal", unit=True)
        self.display_size = _positive(display_size, f"plane {self.name!r} display_size (m)")

    def _geometry(self):
        return np.array(self.point + self.normal)

    def outline(self):
        n = np.asarray(self.normal)
        helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        u = np.cross(n, helper)
        u /= np.linalg.norm(u)
        v = np.cross(n, u)
        h = 0.5 * self.display_size
        c = np.asarray(self.point)
        return [np.array([c - h * u - h * v, c + h * u - h * v, c + h * u + h * v, c - h * u + h * v])], []

    def to_dict(self):
        return {**super().to_dict(), "point": list(self.point), "normal": list(self.normal)}


class Plate(Wall):
    """Finite rectangle, two-sided, zero thickness: ``center`` plus full edge vectors (m).

    ``edge_u`` and ``edge_v`` are the two sides (their lengths are the side lengths) and
    must be perpendicular; the normal is ``edge_u x edge_v``.
    """

    kind = KIND_PLATE

    def __init__(self, center, edge_u, edge_v, material="steel", motion=None, name=None):
        super().__init__(material, motion, name)
        self.center = _vec3(center, f"plate {self.name!r} center (m)")
        eu = np.asarray(_vec3(edge_u, f"plate {self.name!r} edge_u (m)"))
        ev = np.asarray(_vec3(edge_v, f"plate {self.name!r} edge_v (m)"))
        lu, lv = float(np.linalg.norm(eu)), float(np.linalg.norm(ev))
        if lu == 0.0 or lv == 0.0:
            raise SimcoreInputError(
                f"plate {self.name!r}: edge lengths {lu!r}, {lv!r} m must both be > 0")
        cos = abs(float(eu @ ev)) / (lu * lv)
        if cos > 1e-9:
            raise SimcoreInputError(
                f"plate {self.name!r}: edge_u {tuple(eu)} and edge_v {tuple(ev)} are not "
                f"perpendicular (|cos| = {cos:.3g}): give two perpendicular sides")
        self.edge_u = tuple(eu)
        self.edge_v = tuple(ev)

    @property
    def normal(self) -> np.ndarray:
        n = np.cross(self.edge_u, self.edge_v)
        return n / np.linalg.norm(n)

    def _geometry(self):
        return np.concatenate([self.center, 0.5 * np.asarray(self.edge_u), 0.5 * np.asarray(self.edge_v)])

    def corners(self) -> np.ndarray:
        c, u, v = np.asarray(self.center), 0.5 * np.asarray(self.edge_u), 0.5 * np.asarray(self.edge_v)
        return np.array([c - u - v, c + u - v, c + u + v, c - u + v])

    def outline(self):
        return [self.corners()], []

    def to_dict(self):
        return {**super().to_dict(), "center": list(self.center), "edge_u": list(self.edge_u),
                "edge_v": list(self.edge_v)}


class SievePlate(Plate):
    """A plate perforated with a square lattice of ``aperture`` holes ("round" or "square").

    aperture_size: hole diameter (round) or side (square), m; pitch: centre-to-centre
    spacing along both edges, m (> aperture_size); offset: lattice position of one hole
    centre relative to the plate centre along (edge_u, edge_v), m. Holes are drilled only
    where they fit entirely inside the plate.
    """

    kind = KIND_SIEVE

    def __init__(self, center, edge_u, edge_v, aperture="round", aperture_size=0.01, pitch=0.015,
                 offset=(0.0, 0.0), material="steel", motion=None, name=None):
        super().__init__(center, edge_u, edge_v, material, motion, name)
        if aperture not in _APERTURES:
            raise SimcoreInputError(
                f"sieve {self.name!r}: aperture {aperture!r} is unknown: use 'round' or 'square'")
        self.aperture = aperture
        self.aperture_size = _positive(aperture_size, f"sieve {self.name!r} aperture_size (m)")
        self.pitch = _positive(pitch, f"sieve {self.name!r} pitch (m)")
        if self.aperture_size >= self.pitch:
            raise SimcoreInputError(
                f"sieve {self.name!r}: aperture_size {self.aperture_size} m must be smaller than "
                f"pitch {self.pitch} m (holes would merge): enlarge the pitch")
        try:
            off = tuple(float(v) for v in offset)
        except (TypeError, ValueError):
            off = ()
        if len(off) != 2 or not all(math.isfinite(v) for v in off):
            raise SimcoreInputError(f"sieve {self.name!r}: offset {offset!r} must be two finite numbers (m)")
        self.offset = off
        if self.hole_centers().shape[0] == 0:
            raise SimcoreInputError(
                f"sieve {self.name!r}: no aperture of {self.aperture_size} m fits on the plate: "
                "enlarge the plate or shrink the aperture")

    def hole_centers(self) -> np.ndarray:
        """In-plane (a, b) coordinates (m, along unit edge_u and edge_v) of every hole."""
        hu = 0.5 * float(np.linalg.norm(self.edge_u))
        hv = 0.5 * float(np.linalg.norm(self.edge_v))
        half = 0.5 * self.aperture_size
        tol = 1e-12 * (hu + hv)

        def axis(h, off):
            lo = math.ceil((-h + half - tol - off) / self.pitch)
            hi = math.floor((h - half + tol - off) / self.pitch)
            return off + self.pitch * np.arange(lo, hi + 1)

        a, b = np.meshgrid(axis(hu, self.offset[0]), axis(hv, self.offset[1]), indexing="ij")
        return np.column_stack([a.ravel(), b.ravel()])

    @property
    def open_area_fraction(self) -> float:
        """Hole area over plate area (dimensionless)."""
        s = self.aperture_size
        hole = math.pi * s * s / 4.0 if self.aperture == "round" else s * s
        area = float(np.linalg.norm(self.edge_u) * np.linalg.norm(self.edge_v))
        return self.hole_centers().shape[0] * hole / area

    def _geometry(self):
        return np.concatenate([super()._geometry(),
                               [_APERTURES[self.aperture], self.aperture_size, self.pitch, *self.offset]])

    def outline(self):
        c = np.asarray(self.center)
        u = np.asarray(self.edge_u) / np.linalg.norm(self.edge_u)
        v = np.asarray(self.edge_v) / np.linalg.norm(self.edge_v)
        half = 0.5 * self.aperture_size
        if self.aperture == "round":
            ang = np.linspace(0.0, 2.0 * np.pi, 17)[:-1]
            loop = np.column_stack([half * np.cos(ang), half * np.sin(ang)])
        else:
            loop = half * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
        lines = []
        for a, b in self.hole_centers():
            pts = (a + loop[:, :1]) * u + (b + loop[:, 1:]) * v + c
            lines.append(np.vstack([pts, pts[:1]]))
        return [self.corners()], lines

    def to_dict(self):
        return {**super().to_dict(), "aperture": self.aperture, "aperture_size": self.aperture_size,
                "pitch": self.pitch, "offset": list(self.offset)}


class TriangleMesh(Wall):
    """A wall made of triangles (T, 3, 3) in m, two-sided (CAD geometry, e.g. from STL).

    Zero-area triangles are dropped (``n_dropped`` says how many).
    """

    kind = KIND_MESH

    def __init__(self, triangles, material="steel", motion=None, name=None):
        super().__init__(material, motion, name)
        try:
            tri = np.array(triangles, dtype=float)
        except (TypeError, ValueError):
            raise SimcoreInputError(f"mesh {self.name!r}: triangles are not numbers") from None
        if tri.ndim != 3 or tri.shape[1:] != (3, 3):
            raise SimcoreInputError(
                f"mesh {self.name!r}: triangles have shape {tri.shape}, expected (T, 3, 3)")
        if not np.all(np.isfinite(tri)):
            bad = int(np.argwhere(~np.isfinite(tri))[0, 0])
            raise SimcoreInputError(f"mesh {self.name!r}: triangle {bad} has a non-finite coordinate")
        area2 = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
        scale = float(np.ptp(tri.reshape(-1, 3), axis=0).max()) if tri.size else 0.0
        keep = area2 > 1e-14 * max(scale, 1e-300) ** 2
        self.n_dropped = int((~keep).sum())
        tri = tri[keep]
        if tri.shape[0] == 0:
            raise SimcoreInputError(f"mesh {self.name!r} has no triangle of non-zero area")
        self._tris = _morton_sorted(tri).reshape(-1, 9)
        self._nodes, self._n_leaf = _tree_boxes(self._tris, MESH_LEAF)

    @classmethod
    def from_stl(cls, path, scale=1.0, material="steel", motion=None, name=None) -> TriangleMesh:
        """Load an ASCII or binary STL; ``scale`` converts file units to m (1e-3 for mm)."""
        from stl import mesh as stl_mesh  # numpy-stl, imported only when an STL is read

        scale = _positive(scale, f"STL scale for {path}")
        if not os.path.isfile(path):
            raise SimcoreInputError(f"STL file {path} does not exist: check the path")
        try:
            data = stl_mesh.Mesh.from_file(str(path))
        except Exception as exc:  # numpy-stl raises several types for malformed files
            raise SimcoreInputError(f"STL file {path} could not be read ({exc}): "
                                    "export it again as ASCII or binary STL") from None
        vectors = np.asarray(data.vectors, dtype=float)
        if vectors.shape[0] == 0:
            raise SimcoreInputError(f"STL file {path} holds no triangles: export the surface again")
        try:
            return cls(vectors * scale, material, motion,
                       name if name is not None else os.path.splitext(os.path.basename(str(path)))[0])
        except SimcoreInputError as exc:
            raise SimcoreInputError(f"STL file {path}: {exc}") from None

    def triangles(self):
        return self._tris

    def _geometry_rows(self):
        return np.vstack([self._tris, self._nodes])

    def _geometry(self):
        pts = self._tris.reshape(-1, 3)
        c = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
        radius = float(np.sqrt(((pts - c) ** 2).sum(axis=1)).max())
        return np.concatenate([c, [radius * (1.0 + 1e-12) + 1e-15, self._tris.shape[0], MESH_LEAF, self._n_leaf]])

    def outline(self):
        return [t.reshape(3, 3) for t in self._tris], []

    def to_dict(self):
        return {**super().to_dict(), "n_triangles": int(self._tris.shape[0])}


MESH_LEAF = 4  # triangles per leaf of a mesh's bounding-box tree


def _morton_sorted(tri: np.ndarray) -> np.ndarray:
    """Triangles ordered along a Z-order curve of their centroids (neighbours stay close)."""
    c = tri.mean(axis=1)
    lo, span = c.min(axis=0), np.ptp(c, axis=0)
    q = np.floor((c - lo) / np.where(span > 0, span, 1.0) * 1023.0).astype(np.int64)
    code = np.zeros(len(tri), dtype=np.int64)
    for bit in range(10):
        for axis in range(3):
            code |= ((q[:, axis] >> bit) & 1) << (3 * bit + axis)
    return tri[np.argsort(code, kind="stable")]


def _tree_boxes(rows: np.ndarray, leaf: int):
    """Boxes of a complete binary tree (heap order) over leaves of ``leaf`` triangles."""
    n_tri = rows.shape[0]
    n_leaf = 1
    while n_leaf * leaf < n_tri:
        n_leaf *= 2
    boxes = np.zeros((2 * n_leaf - 1, 9))
    boxes[:, :3] = np.inf
    boxes[:, 3:6] = -np.inf
    pts = rows.reshape(-1, 3, 3)
    for j in range(n_leaf):
        chunk = pts[j * leaf:(j + 1) * leaf].reshape(-1, 3)
        if chunk.size:
            boxes[n_leaf - 1 + j, :3] = chunk.min(axis=0)
            boxes[n_leaf - 1 + j, 3:6] = chunk.max(axis=0)
    for i in range(n_leaf - 2, -1, -1):
        boxes[i, :3] = np.minimum(boxes[2 * i + 1, :3], boxes[2 * i + 2, :3])
        boxes[i, 3:6] = np.maximum(boxes[2 * i + 1, 3:6], boxes[2 * i + 2, 3:6])
    return boxes, n_leaf


def box_walls(lo, hi, open_top=True, material="steel", motion=None, prefix="box"):
    """Plates bounding the box lo..hi (m), normals pointing inwards; no lid if open_top."""
    lo = np.asarray(_vec3(lo, f"{prefix} lo (m)"))
    hi = np.asarray(_vec3(hi, f"{prefix} hi (m)"))
    if np.any(hi <= lo):
        raise SimcoreInputError(f"{prefix}: hi {tuple(hi)} must exceed lo {tuple(lo)} on every axis")
    c, L = 0.5 * (lo + hi), hi - lo
    ex, ey, ez = np.diag(L)
    faces = [("floor", c - [0, 0, L[2] / 2], ex, ey), ("x_lo", c - [L[0] / 2, 0, 0], ey, ez),
             ("x_hi", c + [L[0] / 2, 0, 0], ez, ey), ("y_lo", c - [0, L[1] / 2, 0], ez, ex),
             ("y_hi", c + [0, L[1] / 2, 0], ex, ez)]
    if not open_top:
        faces.append(("lid", c + [0, 0, L[2] / 2], ey, ex))
    return [Plate(fc, eu, ev, material, motion, f"{prefix}_{tag}") for tag, fc, eu, ev in faces]


class WallSet:
    """The walls of a run packed into the arrays the engine's force kernel reads.

    ``WallSet(walls, material_index)``: ``walls`` a sequence of Wall objects,
    ``material_index`` the engine's lookup ``name -> int`` (a callable or a mapping; it
    may raise SimcoreInputError for an unknown name). Attributes: ``kinds int64[W]``,
    ``params float64[W, WALL_NPARAM]``, ``tris float64[T, 9]`` (m), ``tri_start
    int64[W + 1]``, ``material int64[W]``, ``names``.
    """

    def __init__(self, walls=(), material_index=None, present=None):
        self.walls = list(walls)
        n = len(self.walls)
        self.kinds = np.zeros(n, dtype=np.int64)
        self.params = np.zeros((n, WALL_NPARAM))
        self.material = np.zeros(n, dtype=np.int64)
        self.tri_start = np.zeros(n + 1, dtype=np.int64)
        chunks = [np.zeros((0, 9))]
        for k, wall in enumerate(self.walls):
            if not isinstance(wall, Wall):
                raise SimcoreInputError(
                    f"wall {k} ({wall!r}) is not a wall: use Plane, Plate, SievePlate or TriangleMesh")
            self.kinds[k] = wall.kind
            self.params[k] = wall.params_row() if present is None else wall.params_row(present[k])
            self.material[k] = self._material_id(wall, material_index)
            tris = wall.kernel_rows()
            chunks.append(tris)
            self.tri_start[k + 1] = self.tri_start[k] + tris.shape[0]
        self.tris = np.ascontiguousarray(np.vstack(chunks), dtype=float)
        self.names = [w.name for w in self.walls]

    @staticmethod
    def _material_id(wall, material_index) -> int:
        if not isinstance(wall.material, str):
            return int(wall.material)
        if material_index is None:
            raise SimcoreInputError(
                f"wall {wall.name!r}: material {wall.material!r} needs the engine's material_index")
        if callable(material_index):
            return int(material_index(wall.material))
        if wall.material not in material_index:
            raise SimcoreInputError(
                f"wall {wall.name!r}: material {wall.material!r} is unknown; known: {sorted(material_index)}")
        return int(material_index[wall.material])

    def kernel_args(self) -> tuple:
        """The walls as the engine's kernels take them: one tuple, read only by the entry
        functions of simcore.wall_kernels (wall_count, contact_of_wall, ...)."""
        return (self.kinds, self.params, self.tris, self.tri_start, self.material)

    def __len__(self):
        return len(self.walls)

    def __iter__(self):
        return iter(self.walls)

    def contact(self, k, x, y, z, r, t=0.0):
        """``wall_contact`` of wall slot k, as the engine calls it."""
        return wall_contact(self.kinds[k], self.params[k], self.tris, self.tri_start[k],
                            self.tri_start[k + 1], float(t), float(x), float(y), float(z), float(r))

    def world_outlines(self, t: float = 0.0):
        """Per wall (polygons, polylines) in world coordinates at time t (s), for VTK."""
        out = []
        for k, wall in enumerate(self.walls):
            polys, lines = wall.outline()
            tab = np.ascontiguousarray(wall.motion.rows(), dtype=float)
            out.append(([points_to_world(self.params[k], tab, float(t), np.ascontiguousarray(p, dtype=float))
                         for p in polys],
                        [points_to_world(self.params[k], tab, float(t), np.ascontiguousarray(q, dtype=float))
                         for q in lines]))
        return out

    def to_dict(self) -> dict:
        return {"walls": [w.to_dict() for w in self.walls]}
