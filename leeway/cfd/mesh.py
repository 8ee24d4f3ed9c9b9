"""gmsh meshing of the CFD domain around a body, and the finite-volume mesh read with meshio.

The domain is a rectangle extending ``upstream`` characteristic lengths ahead of the body,
``downstream`` behind and ``lateral`` to each side (the paper: at least 10 from the body).
Triangles are refined towards the wall by a distance/threshold size field and in the wake by a
box field.  Physical groups: ``inlet`` (upstream edge), ``lateral`` (top and bottom edges),
``outlet`` (downstream edge), ``wall`` (the body), ``fluid`` (the surface).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from leeway.cfd.geometry import Shape, outline
from leeway.errors import MeshError
from leeway.params import CfdMesh

_MESH = CfdMesh()

BOUNDARIES = ("inlet", "lateral", "outlet", "wall")
KIND = {name: i for i, name in enumerate(BOUNDARIES)}


@dataclass(frozen=True)
class MeshSpec:
    """Mesh settings, lengths in characteristic lengths of the body."""

    # defaults are params.yaml's cfd.mesh section (leeway.cfd.case.mesh_spec builds it from params)
    h_wall: float = _MESH.h_wall
    h_near: float = _MESH.h_near
    h_wake: float = _MESH.h_wake
    h_far: float = _MESH.h_far
    wake_length: float = _MESH.wake_length
    wake_width: float = _MESH.wake_width
    upstream: float = _MESH.upstream
    downstream: float = _MESH.downstream
    lateral: float = _MESH.lateral


def generate_mesh(shape: Shape, path: str | Path, spec: MeshSpec = MeshSpec()) -> Path:
    """Mesh the domain around ``shape`` (normalised to size 1) with gmsh and write ``path``
    (gmsh MSH 4.1).  Raises :class:`MeshError` naming the shape if gmsh fails."""
    import gmsh

    path = Path(path)
    unit = Shape(shape.family, 1.0, shape.angle_deg, shape.aspect)
    body = outline(unit, n_curve=max(64, int(np.ceil(np.pi / spec.h_wall))))
    gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)
        gmsh.model.add("leeway_cfd")
        geo = gmsh.model.geo
        x0, x1, y0, y1 = -spec.upstream, spec.downstream, -spec.lateral, spec.lateral
        corners = [geo.addPoint(x, y, 0, spec.h_far) for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))]
        bottom = geo.addLine(corners[0], corners[1])
        outlet = geo.addLine(corners[1], corners[2])
        top = geo.addLine(corners[2], corners[3])
        inlet = geo.addLine(corners[3], corners[0])
        outer = geo.addCurveLoop([bottom, outlet, top, inlet])
        bpts = [geo.addPoint(x, y, 0, spec.h_wall) for x, y in body]
        blines = [geo.addLine(bpts[i], bpts[(i + 1) % len(bpts)]) for i in range(len(bpts))]
        hole = geo.addCurveLoop(blines)
        surf = geo.addPlaneSurface([outer, hole])
        geo.synchronize()
        gmsh.model.addPhysicalGroup(1, [inlet], name="inlet")
        gmsh.model.addPhysicalGroup(1, [bottom, top], name="lateral")
        gmsh.model.addPhysicalGroup(1, [outlet], name="outlet")
        gmsh.model.addPhysicalGroup(1, blines, name="wall")
        gmsh.model.addPhysicalGroup(2, [surf], name="fluid")

        fld = gmsh.model.mesh.field
        dist = fld.add("Distance")
        fld.setNumbers(dist, "CurvesList", blines)
        fld.setNumber(dist, "Sampling", 20)
        near = fld.add("Threshold")
        fld.setNumber(near, "InField", dist)
        fld.setNumber(near, "SizeMin", spec.h_wall)
        fld.setNumber(near, "SizeMax", spec.h_near)
        fld.setNumber(near, "DistMin", 0.5 * spec.h_wall)
        fld.setNumber(near, "DistMax", 0.6)
        fld.setNumber(near, "StopAtDistMax", 1)
        far = fld.add("Threshold")
        fld.setNumber(far, "InField", dist)
        fld.setNumber(far, "SizeMin", spec.h_near)
        fld.setNumber(far, "SizeMax", spec.h_far)
        fld.setNumber(far, "DistMin", 0.6)
        fld.setNumber(far, "DistMax", 0.6 * spec.lateral)
        wake = fld.add("Box")
        fld.setNumber(wake, "VIn", spec.h_wake)
        fld.setNumber(wake, "VOut", spec.h_far)
        fld.setNumber(wake, "XMin", -0.6)
        fld.setNumber(wake, "XMax", spec.wake_length)
        fld.setNumber(wake, "YMin", -0.5 * spec.wake_width)
        fld.setNumber(wake, "YMax", 0.5 * spec.wake_width)
        fld.setNumber(wake, "Thickness", 0.5 * spec.wake_width)
        both = fld.add("Min")
        fld.setNumbers(both, "FieldsList", [near, far, wake])
        fld.setAsBackgroundMesh(both)
        for opt in ("Mesh.MeshSizeFromPoints", "Mesh.MeshSizeFromCurvature", "Mesh.MeshSizeExtendFromBoundary"):
            gmsh.option.setNumber(opt, 0)
        gmsh.option.setNumber("Mesh.Algorithm", 6)  # Frontal-Delaunay
        gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
        gmsh.option.setNumber("Mesh.RandomSeed", 1)
        gmsh.model.mesh.generate(2)
        path.parent.mkdir(parents=True, exist_ok=True)
        gmsh.write(str(path))
    except Exception as exc:  # gmsh raises plain Exception
        raise MeshError(f"gmsh failed for {shape}: {exc}") from None
    finally:
        gmsh.finalize()
    return path


@dataclass(frozen=True)
class FVMesh:
    """Cell-centred finite-volume connectivity and geometry of a triangle mesh.

    Faces are ordered interior first (``n_interior``), then boundary faces.  ``face_right``
    indexes the extended state ``[cells; ghosts]``: a boundary face ``f`` has ghost
    ``n_cells + (f - n_interior)``.  Normals point from the left cell to the right one.
    """

    points: np.ndarray          # (P, 2)
    cells: np.ndarray           # (N, 3) vertex indices, counter-clockwise
    centroid: np.ndarray        # (N, 2)
    area: np.ndarray            # (N,)
    face_left: np.ndarray       # (F,) cell
    face_right: np.ndarray      # (F,) cell or ghost
    face_normal: np.ndarray     # (F, 2) unit
    face_length: np.ndarray     # (F,)
    face_mid: np.ndarray        # (F, 2)
    n_interior: int
    boundary_kind: np.ndarray   # (B,) index into BOUNDARIES
    ghost_pos: np.ndarray       # (B, 2) mirror of the left centroid across the face
    cell_faces: np.ndarray      # (N, 3) face of each cell side
    cell_sign: np.ndarray       # (N, 3) +1 if the cell is the face's left cell, else -1
    cell_nbr: np.ndarray        # (N, 3) neighbour cell or ghost across each side
    lsq: np.ndarray             # (N, 3, 2) least-squares gradient weights
    face_slot: np.ndarray       # (F, 2) flat index cell*3+side of the left/right side (-1: ghost)

    @property
    def n_cells(self) -> int:
        return self.cells.shape[0]

    @property
    def n_boundary(self) -> int:
        return self.face_left.size - self.n_interior


def read_mesh(path: str | Path, renumber: bool = False) -> FVMesh:
    """Read a gmsh file with meshio and build the finite-volume mesh (``renumber``: vertices and
    cells in reverse Cuthill-McKee order first, see :func:`rcm_renumber`)."""
    import meshio

    path = Path(path)
    try:
        m = meshio.read(path)
    except Exception as exc:
        raise MeshError(f"{path}: cannot read mesh: {exc}") from None
    if "triangle" not in m.cells_dict or "line" not in m.cells_dict:
        raise MeshError(f"{path}: expected triangles and boundary lines")
    tags = {v[0]: k for k, v in m.field_data.items() if v[1] == 1}
    line_phys = m.cell_data_dict["gmsh:physical"]["line"]
    missing = [b for b in BOUNDARIES if b not in tags.values()]
    if missing:
        raise MeshError(f"{path}: missing physical groups {missing}")
    points, tri, lines = (m.points[:, :2].astype(float), m.cells_dict["triangle"].astype(np.int64),
                          m.cells_dict["line"].astype(np.int64))
    if renumber:
        points, tri, lines = rcm_renumber(points, tri, lines)
    return build_fv_mesh(points, tri, lines, np.array([KIND[tags[t]] for t in line_phys]))


def rcm_renumber(points: np.ndarray, tri: np.ndarray, lines: np.ndarray):
    """Vertices in reverse Cuthill-McKee order of the vertex graph, cells sorted by their lowest
    new vertex: neighbouring cells and faces (faces are numbered by their vertex pair in
    :func:`build_fv_mesh`) get nearby indices, so the residual's gathers touch nearby memory.
    Returns ``(points, tri, lines)`` renumbered (the boundary lines keep their order)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import reverse_cuthill_mckee

    n = points.shape[0]
    e = np.r_[tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]
    graph = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n)).tocsr()
    order = reverse_cuthill_mckee(graph + graph.T, symmetric_mode=True)
    new = np.empty(n, np.int64)
    new[order] = np.arange(n)
    t = new[tri]
    t = t[np.lexsort((t.max(axis=1), t.min(axis=1)))]
    return points[order], t, new[lines]


def build_fv_mesh(points: np.ndarray, tri: np.ndarray, lines: np.ndarray, line_kind: np.ndarray) -> FVMesh:
    """Finite-volume connectivity from triangles and tagged boundary lines."""
    p = points
    a = 0.5 * ((p[tri[:, 1], 0] - p[tri[:, 0], 0]) * (p[tri[:, 2], 1] - p[tri[:, 0], 1])
               - (p[tri[:, 2], 0] - p[tri[:, 0], 0]) * (p[tri[:, 1], 1] - p[tri[:, 0], 1]))
    tri = np.where((a < 0)[:, None], tri[:, [0, 2, 1]], tri)
    area = np.abs(a)
    if np.any(area < 1e-14):
        raise MeshError("degenerate (zero-area) triangles in the mesh")
    n = tri.shape[0]
    centroid = p[tri].mean(axis=1)
    # side k of a cell joins vertices k and k+1 (counter-clockwise)
    e0 = tri.reshape(-1)
    e1 = np.roll(tri, -1, axis=1).reshape(-1)
    key = np.sort(np.c_[e0, e1], axis=1)
    uniq, inv, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    inv = inv.reshape(-1)
    if np.any(counts > 2):
        raise MeshError("non-manifold mesh: an edge is shared by more than two triangles")
    order = np.argsort(inv, kind="stable")
    first = np.full(uniq.shape[0], -1)
    second = np.full(uniq.shape[0], -1)
    sorted_inv = inv[order]
    starts = np.r_[0, np.flatnonzero(np.diff(sorted_inv)) + 1]
    first[sorted_inv[starts]] = order[starts]
    two = counts[sorted_inv[starts]] == 2
    second[sorted_inv[starts[two]]] = order[starts[two] + 1]
    interior = np.flatnonzero(second >= 0)
    boundary = np.flatnonzero(second < 0)
    # boundary tags by vertex pair
    lkey = np.sort(lines, axis=1)
    lookup = {tuple(k): kind for k, kind in zip(lkey.tolist(), line_kind.tolist())}
    bkind = np.array([lookup.get(tuple(uniq[f]), -1) for f in boundary])
    if np.any(bkind < 0):
        raise MeshError(f"{int(np.sum(bkind < 0))} boundary edges carry no physical group")
    faces = np.r_[interior, boundary]
    n_int = interior.size
    left_slot = first[faces]
    right_slot = np.r_[second[interior], np.full(boundary.size, -1)]
    face_left = left_slot // 3
    ghost = n + np.arange(boundary.size)
    face_right = np.r_[right_slot[:n_int] // 3, ghost]
    # geometry from the left cell's side (counter-clockwise: outward normal = (dy, -dx))
    va, vb = e0[left_slot], e1[left_slot]
    d = p[vb] - p[va]
    length = np.hypot(d[:, 0], d[:, 1])
    normal = np.c_[d[:, 1], -d[:, 0]] / length[:, None]
    mid = 0.5 * (p[va] + p[vb])
    xl = centroid[face_left]
    bn = normal[n_int:]
    ghost_pos = xl[n_int:] + 2.0 * np.sum((mid[n_int:] - xl[n_int:]) * bn, axis=1)[:, None] * bn
    # per-cell side tables
    face_of_slot = np.empty(3 * n, dtype=np.int64)
    sign_of_slot = np.empty(3 * n)
    face_of_slot[left_slot] = np.arange(faces.size)
    sign_of_slot[left_slot] = 1.0
    face_of_slot[right_slot[:n_int]] = np.arange(n_int)
    sign_of_slot[right_slot[:n_int]] = -1.0
    cell_faces = face_of_slot.reshape(n, 3)
    cell_sign = sign_of_slot.reshape(n, 3)
    nbr_slot = np.where(sign_of_slot > 0, np.r_[face_right][face_of_slot], face_left[face_of_slot])
    cell_nbr = nbr_slot.reshape(n, 3)
    pos_ext = np.r_[centroid, ghost_pos]
    dx = pos_ext[cell_nbr] - centroid[:, None, :]  # (N,3,2)
    w = 1.0 / np.sum(dx * dx, axis=2)
    mtx = np.einsum("nk,nki,nkj->nij", w, dx, dx)
    lsq = np.einsum("nij,nkj->nki", np.linalg.inv(mtx), dx) * w[:, :, None]
    face_slot = np.c_[left_slot, right_slot]
    return FVMesh(p, tri, centroid, area, face_left, face_right, normal, length, mid, n_int,
                  bkind, ghost_pos, cell_faces, cell_sign, cell_nbr, lsq, face_slot)
