"""The built-in ``hinge_plate``: a flat stamped automotive-style hinge plate.

A 120 x 70 x 4 mm steel plate (x long, y wide, z thickness) with two 12 mm
round holes at x = ±40 mm on the centre line and a 4 mm thick lip bent up 12 mm
along its +y edge. Built with the plate underside at z = 0, then recentred on
the centre of mass. Units: metres, radians.

Visual mesh: the plate faces are split into x-columns; the two hole columns
are triangulated by zipping the hole polygon to the column outline by angle,
the plain columns by a fan from their centroid, so the surface is watertight
without a boolean library.
"""

from __future__ import annotations

import numpy as np
import trimesh

from binpick.cell.sim.parts.geometry import Hull, PartGeometry, keep_sites_that_fit, make_part
from binpick.cell.sim.parts.primitives import box, prism

LENGTH_M, WIDTH_M, THICKNESS_M = 0.120, 0.070, 0.004
HOLE_RADIUS_M = 0.006
HOLE_X_M = (-0.040, 0.040)  # hole centres, y = 0
LIP_HEIGHT_M = 0.012  # above the plate's top face
HOLE_SEGMENTS = 32
HOLE_HALF_M = 0.010  # half width of the column (and collision square) around each hole
RGBA = (0.22, 0.23, 0.26, 1.0)  # black e-coated steel

# Column edges along x; columns 1 and 3 are the squares holding the holes.
_X = (
    -0.5 * LENGTH_M,
    HOLE_X_M[0] - HOLE_HALF_M,
    HOLE_X_M[0] + HOLE_HALF_M,
    HOLE_X_M[1] - HOLE_HALF_M,
    HOLE_X_M[1] + HOLE_HALF_M,
    0.5 * LENGTH_M,
)
_Y0, _Y1, _YLIP = -0.5 * WIDTH_M, 0.5 * WIDTH_M, 0.5 * WIDTH_M - THICKNESS_M
_ZTOP, _ZLIP = THICKNESS_M, THICKNESS_M + LIP_HEIGHT_M


def _circle(cx: float) -> np.ndarray:
    """(HOLE_SEGMENTS,2) hole polygon around (cx, 0), counter-clockwise from angle 0."""
    a = np.arange(HOLE_SEGMENTS) * 2 * np.pi / HOLE_SEGMENTS
    return np.column_stack([cx + HOLE_RADIUS_M * np.cos(a), HOLE_RADIUS_M * np.sin(a)])


def _side_points(cx: float, xa: float, xb: float, y0: float, y1: float) -> np.ndarray:
    """Hole-ray hits on the column's vertical sides x = xa, xb (corners excluded), (K,2)."""
    pts = []
    for a in np.arange(HOLE_SEGMENTS) * 2 * np.pi / HOLE_SEGMENTS:
        c, s = np.cos(a), np.sin(a)
        if abs(c) < 1e-12:
            continue
        x = xb if c > 0 else xa
        y = (x - cx) * s / c
        if y0 < y < y1:
            pts.append((x, y))
    return np.array(pts)


def _hole_column(cx: float, xa: float, xb: float, y0: float, y1: float) -> list[np.ndarray]:
    """2D triangles of the column [xa, xb] x [y0, y1] minus the hole at (cx, 0), zipped by angle."""
    corners = np.array([[xa, y0], [xb, y0], [xb, y1], [xa, y1]])
    outline = np.vstack([corners, _side_points(cx, xa, xb, y0, y1)])
    ang = lambda p: np.mod(np.arctan2(p[:, 1], p[:, 0] - cx), 2 * np.pi)  # noqa: E731
    outline = outline[np.argsort(ang(outline), kind="stable")]
    circ = _circle(cx)
    ca, oa = ang(circ), ang(outline)
    ca = np.append(ca, 2 * np.pi)
    oa = np.append(oa, oa[0] + 2 * np.pi)
    i = j = 0
    n, m = len(circ), len(outline)
    tris: list[np.ndarray] = []
    while i < n or j < m:
        if j >= m or (i < n and ca[i + 1] <= oa[j + 1] + 1e-12):
            tris.append(np.array([circ[i % n], circ[(i + 1) % n], outline[j % m]]))
            i += 1
        else:
            tris.append(np.array([circ[i % n], outline[(j + 1) % m], outline[j % m]]))
            j += 1
    return tris


def _fan(poly: np.ndarray) -> list[np.ndarray]:
    """2D triangles fanning a convex polygon (collinear vertices allowed) from its centroid."""
    c = poly.mean(axis=0)
    return [np.array([c, poly[k], poly[(k + 1) % len(poly)]]) for k in range(len(poly))]


def _plate_face(y1: float) -> list[np.ndarray]:
    """2D triangles of the plate face spanning y in [_Y0, y1] with both holes cut out."""
    tris: list[np.ndarray] = []
    holes = (1, 3)
    for k in range(5):
        xa, xb = _X[k], _X[k + 1]
        if k in holes:
            tris += _hole_column(0.5 * (xa + xb), xa, xb, _Y0, y1)
            continue
        shared = {}  # the neighbouring hole column's ray hits on our shared side
        for nb, x in ((k + 1, xb), (k - 1, xa)):
            if nb in holes:
                pts = _side_points(0.5 * (_X[nb] + _X[nb + 1]), _X[nb], _X[nb + 1], _Y0, y1)
                shared[x] = pts[pts[:, 0] == x]
        right = sorted(shared.get(xb, []), key=lambda p: p[1])
        left = sorted(shared.get(xa, []), key=lambda p: -p[1])
        poly = np.array([[xa, _Y0], [xb, _Y0], *right, [xb, y1], [xa, y1], *left])
        tris += _fan(poly)
    return tris


def _lift(tris2d: list[np.ndarray], z: float) -> list[np.ndarray]:
    return [np.column_stack([t, np.full(3, z)]) for t in tris2d]


def _quad(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> list[np.ndarray]:
    return [np.array([a, b, c]), np.array([a, c, d])]


def _oriented(tris: list[np.ndarray], outward: np.ndarray | list[np.ndarray]) -> list[np.ndarray]:
    """Flip each (3,3) triangle whose normal disagrees with its desired outward direction."""
    out = []
    for k, t in enumerate(tris):
        want = outward[k] if isinstance(outward, list) else outward
        n = np.cross(t[1] - t[0], t[2] - t[0])
        out.append(t if np.dot(n, want) > 0 else t[::-1])
    return out


def visual_mesh() -> Hull:
    """Watertight outward-facing mesh of the plate + lip + holes, plate underside at z = 0."""
    tris = _oriented(_lift(_plate_face(_Y1), 0.0), np.array([0, 0, -1.0]))
    tris += _oriented(_lift(_plate_face(_YLIP), _ZTOP), np.array([0, 0, 1.0]))
    strips = [  # (y, z) start, (y, z) end, outward normal of the x-extruded profile edge
        ((_Y1, 0.0), (_Y1, _ZLIP), (0, 1, 0)),
        ((_Y1, _ZLIP), (_YLIP, _ZLIP), (0, 0, 1)),
        ((_YLIP, _ZLIP), (_YLIP, _ZTOP), (0, -1, 0)),
        ((_Y0, _ZTOP), (_Y0, 0.0), (0, -1, 0)),
    ]
    for (ya, za), (yb, zb), nrm in strips:
        for xa, xb in zip(_X[:-1], _X[1:]):
            corners = ((xa, ya, za), (xa, yb, zb), (xb, yb, zb), (xb, ya, za))
            q = _quad(*(np.array(c, dtype=float) for c in corners))
            tris += _oriented(q, np.array(nrm, float))
    lprof = [(_Y0, 0.0), (_Y1, 0.0), (_Y1, _ZLIP), (_YLIP, _ZLIP), (_YLIP, _ZTOP), (_Y0, _ZTOP)]
    reflex = np.array([_YLIP, _ZTOP])
    for x, sx in ((_X[0], -1.0), (_X[-1], 1.0)):
        cap = [np.array([reflex, lprof[k], lprof[(k + 1) % 6]]) for k in (5, 0, 1, 2)]
        cap3 = [np.column_stack([np.full(3, x), t]) for t in cap]
        tris += _oriented(cap3, np.array([sx, 0, 0]))
    for cx in HOLE_X_M:
        circ = _circle(cx)
        for k in range(HOLE_SEGMENTS):
            a, b = circ[k], circ[(k + 1) % HOLE_SEGMENTS]
            q = _quad(np.r_[a, 0.0], np.r_[b, 0.0], np.r_[b, _ZTOP], np.r_[a, _ZTOP])
            mid = 0.5 * (a + b) - (cx, 0.0)
            tris += _oriented(q, np.r_[-mid, 0.0])
    tri = np.array(tris).reshape(-1, 3)
    mesh = trimesh.Trimesh(vertices=tri, faces=np.arange(len(tri)).reshape(-1, 3), process=True)
    return np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int32)


def collision_hulls() -> list[Hull]:
    """22 convex pieces: two long bands, three plain blocks, 8 wedges around each hole, the lip.

    The wedges' inner edges are chords, so each hole is an inscribed octagon.
    """
    h, t = HOLE_HALF_M, THICKNESS_M
    hulls = [
        box((LENGTH_M, _Y1 - h, t), (0.0, 0.5 * (_Y1 + h), 0.5 * t)),
        box((LENGTH_M, -h - _Y0, t), (0.0, 0.5 * (_Y0 - h), 0.5 * t)),
        box((LENGTH_M, t, LIP_HEIGHT_M), (0.0, 0.5 * (_YLIP + _Y1), 0.5 * (_ZTOP + _ZLIP))),
    ]
    for xa, xb in ((_X[0], _X[1]), (_X[2], _X[3]), (_X[4], _X[5])):
        hulls.append(box((xb - xa, 2 * h, t), (0.5 * (xa + xb), 0.0, 0.5 * t)))
    for cx in HOLE_X_M:
        for k in range(8):
            t0, t1 = k * np.pi / 4, (k + 1) * np.pi / 4
            d0, d1 = np.array([np.cos(t0), np.sin(t0)]), np.array([np.cos(t1), np.sin(t1)])
            # hole chord inside, the square's side (ray hits at the 45-degree steps) outside
            on_square = [h / np.abs(d).max() * d for d in (d0, d1)]
            quad = np.array([HOLE_RADIUS_M * d0, *on_square, HOLE_RADIUS_M * d1]) + (cx, 0.0)
            hulls.append(prism(quad, 0.0, t))
    return hulls


def hinge_plate(cup_radius_m: float) -> PartGeometry:
    """The hinge plate; suction sites between the holes on the top (+z) and underside (-z)."""
    vertices, faces = visual_mesh()
    hole_clear = min(abs(x) for x in HOLE_X_M) - HOLE_RADIUS_M
    y_top = 0.5 * (_Y0 + _YLIP)  # middle of the top face between the front edge and the lip
    points = np.array([[0.0, y_top, _ZTOP], [0.0, 0.0, 0.0]])
    normals = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    clear = np.array([min(hole_clear, _YLIP - y_top), min(hole_clear, _Y1)])
    sites, normals = keep_sites_that_fit(points, normals, clear, cup_radius_m)
    return make_part(
        name="hinge_plate",
        vertices=vertices,
        faces=faces,
        hulls=collision_hulls(),
        sites=sites,
        normals=normals,
        rgba=RGBA,
        symmetric_about_z=False,
        source="builtin:hinge_plate",
    )
