"""Hard cases: what a renderer gets wrong first (clipping, precision, grazing light, extreme
shininess, mirrored objects, polygons that are not triangles, back faces, tiny triangles).

    21_hard_near_plane  22_hard_far_from_origin  23_hard_grazing_light  24_hard_shininess_extremes
    25_hard_mirrored  26_hard_ngons_concave  27_hard_open_mesh_inside  28_hard_tiny_sliver
"""

from __future__ import annotations

import math

from .builder import Stage, gn_fan, gn_grid
from .layout import FACE_CAMERA, ROW4_X, ROW_LIGHT_DIR, sphere_row, white_light
from .registry import scene


NEAR_EYE_HEIGHT = 0.05
NEAR_PITCH_DEG = 12.0  # below the horizon
NEAR_LENS = 24.0
NEAR_CLIP = 0.1


@scene("21_hard_near_plane", "Ground crossing the near plane, behind the camera", "hard case: clipping",
       "A 200 x 200 ground quad (two triangles) under a camera 0.05 above it with clip start 0.1: the "
       "ground passes behind the camera and the near plane cuts it inside the view (the bottom rows).",
       group="hard")
def _near_plane(st: Stage):
    eye = (0.0, 0.0, NEAR_EYE_HEIGHT)
    p = math.radians(NEAR_PITCH_DEG)
    st.perspective(eye, (0.0, math.cos(p), NEAR_EYE_HEIGHT - math.sin(p)), lens=NEAR_LENS, clip=(NEAR_CLIP, 1000.0))
    st.world((0.1, 0.12, 0.18))
    st.phong(ambient=0.1)
    st.grid("Ground", st.material("Ground", ka=0.5, kd=0.5, ks=0.3, n=8), 200.0, 200.0, 1, 1)
    st.sphere("Sphere", st.material("Red", ka=(0.8, 0.2, 0.2), kd=(0.8, 0.2, 0.2), ks=0.5, n=30), (0.5, 2.5, 0.2),
              48, 24, 0.2)
    st.light("point", "Light", (-2.0, 3.0, 3.0), phong=white_light())


FAR_OFFSET = (6.0e4, 8.0e4, 0.0)  # |offset| = 1e5


@scene("22_hard_far_from_origin", "Geometry 1e5 units from the origin", "hard case: precision",
       "The whole scene (camera, light, objects) is moved to (60000, 80000, 0): a sphere placed by its "
       "object transform and a cube whose vertex coordinates themselves are 1e5 from the origin. It must "
       "render as it does at the origin.", group="hard")
def _far(st: Stage):
    o = FAR_OFFSET
    at = lambda x, y, z: (o[0] + x, o[1] + y, o[2] + z)  # noqa: E731
    st.perspective(at(0.0, -7.5, 2.0), at(0.0, 0.0, 0.2), lens=45.0, clip=(0.1, 100.0))
    st.world((0.02, 0.02, 0.03))
    st.phong(ambient=0.1)
    st.sphere("Sphere", st.material("Red", ka=(0.8, 0.3, 0.2), kd=(0.8, 0.3, 0.2), ks=0.6, n=40), at(-1.3, 0.0, 0.0),
              48, 24, 1.0)
    cube_verts = [at(1.3 + x, y, z) for x in (-0.7, 0.7) for y in (-0.7, 0.7) for z in (-0.7, 0.7)]
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    st.obj("CubeFarVertices", st.pydata_mesh("CubeFarVertices", cube_verts, faces),
           st.material("Blue", ka=(0.2, 0.4, 0.8), kd=(0.2, 0.4, 0.8), ks=0.3, n=10))
    st.light("point", "Light", at(-3.0, -4.0, 4.0), phong=white_light())


GRAZING_DEG = 89.5
GRAZING_KD = 0.8
GRAZING_KA = 0.05
GRAZING_WARM = (1.0, 0.8, 0.6)


@scene("23_hard_grazing_light", "Grazing light", "hard case: theta near 90 degrees",
       "Two directional lights skimming a ground: a warm one at 89.5 degrees from the normal (cos theta "
       "= 0.0087) and a blue one at exactly 90 degrees (no diffuse, \"nulle pour un éclairage rasant\").",
       group="hard")
def _grazing(st: Stage):
    st.perspective((0.0, -8.0, 4.0), (0.0, 0.0, 0.5), lens=40.0)
    st.world((0.02, 0.02, 0.03))
    st.phong(ambient=1.0)
    st.grid("Ground", st.material("Ground", ka=GRAZING_KA, kd=GRAZING_KD, ks=0.0), 12.0, 12.0, 24, 24)
    st.sphere("Sphere", st.material("Sphere", ka=0.05, kd=0.8, ks=0.5, n=20), (0.0, 0.0, 1.0), 64, 32, 1.0)
    g = math.radians(GRAZING_DEG)
    st.light("directional", "Warm", (0.0, 0.0, 5.0), direction=(math.sin(g), 0.0, -math.cos(g)),
             phong={"diffuse": GRAZING_WARM, "specular": GRAZING_WARM})
    st.light("directional", "Blue", (0.0, 0.0, 5.0), direction=(0.0, -1.0, 0.0),
             phong={"diffuse": (0.2, 0.4, 1.0), "specular": (0.2, 0.4, 1.0)})


SHININESS_EXTREMES = (("Reference", 0.0, 20.0), ("n0", 0.5, 0.0), ("n128", 0.5, 128.0), ("n1e4", 0.5, 1.0e4))


@scene("24_hard_shininess_extremes", "Shininess 0 and 1e4", "hard case: n at both ends",
       "Ks = 0 reference, then Ks = 0.5 with n = 0 ((cos alpha)^0 = 1: a uniform specular layer over the "
       "lit half), n = 128 (OpenGL's maximum) and n = 10000 (a highlight smaller than a pixel).", group="hard")
def _shininess(st: Stage):
    st.ortho_front()
    st.world((0.0, 0.0, 0.0))
    st.phong(ambient=1.0)
    mats = [st.material(name, ka=0.1, kd=0.5, ks=ks, n=n) for name, ks, n in SHININESS_EXTREMES]
    sphere_row(st, mats, ROW4_X)
    st.light("directional", "Sun", (0.0, -5.0, 5.0), direction=ROW_LIGHT_DIR, phong=white_light())


def _l_block():
    """An L-shaped prism (concave n-gon caps): asymmetric, so its mirror image is visibly different."""
    outline = [(0.0, 0.0), (1.2, 0.0), (1.2, 0.4), (0.4, 0.4), (0.4, 1.6), (0.0, 1.6)]  # CCW in (x, z)
    cx, cz = 0.5, 0.7
    outline = [(x - cx, z - cz) for x, z in outline]
    n = len(outline)
    verts = [(x, -0.3, z) for x, z in outline] + [(x, 0.3, z) for x, z in outline]
    faces = [tuple(range(n)), tuple(range(2 * n - 1, n - 1, -1))]  # front (-Y) CCW from -Y, back reversed
    for i in range(n):
        j = (i + 1) % n
        faces.append((i, n + i, n + j, j))
    return verts, faces


MIRROR_TILT = (math.radians(15.0), 0.0, math.radians(30.0))


@scene("25_hard_mirrored", "Mirrored (negative-scale) objects", "hard case: det(M) < 0",
       "A sphere with scale (-1, 1, 1) next to the same sphere unscaled: identical images (normals and "
       "winding survive the mirror); an L-shaped block and its mirror image (scale x = -1).", group="hard")
def _mirrored(st: Stage):
    st.ortho_front()
    st.world((0.02, 0.02, 0.03))
    st.phong(ambient=1.0)
    mat = st.material("Green", ka=0.1, kd=(0.3, 0.7, 0.35), ks=0.5, n=30)
    st.sphere("Sphere", mat, (-3.0, 0.0, 0.0), radius=0.8)
    st.sphere("SphereMirrored", mat, (-1.0, 0.0, 0.0), radius=0.8, scale=(-1.0, 1.0, 1.0))
    lv, lf = _l_block()
    block = st.pydata_mesh("LBlock", lv, lf)
    bmat = st.material("Orange", ka=0.1, kd=(0.8, 0.45, 0.2), ks=0.4, n=20)
    st.obj("LBlock", block, bmat, (1.5, 0.0, 0.0), MIRROR_TILT)
    # World mirror about x = 2.5: location mirrored, z rotation negated, local x scale -1.
    st.obj("LBlockMirrored", block, bmat, (3.5, 0.0, 0.0), (MIRROR_TILT[0], 0.0, -MIRROR_TILT[2]), (-1.0, 1.0, 1.0))
    st.light("directional", "Sun", (0.0, -5.0, 5.0), direction=ROW_LIGHT_DIR, phong=white_light())


def _regular(n, r, phase=0.0):
    return [(r * math.cos(phase + 2 * math.pi * k / n), r * math.sin(phase + 2 * math.pi * k / n)) for k in range(n)]


def ngon_shapes():
    """name -> (centre x, outline CCW in (x, z) relative to the centre, y offsets or None)."""
    star = [(p if k % 2 == 0 else q) for k, (p, q) in enumerate(zip(_regular(10, 1.0, math.pi / 2),
                                                                     _regular(10, 0.42, math.pi / 2)))]
    return {
        "Hexagon": (-3.8, _regular(6, 0.9), None),
        "Star": (-1.6, star, None),
        "LShape": (0.6, [(-0.7, -0.8), (0.7, -0.8), (0.7, -0.3), (-0.2, -0.3), (-0.2, 0.9), (-0.7, 0.9)], None),
        "Comb": (2.4, [(-0.6, -0.8), (0.6, -0.8), (0.6, 0.8), (0.3, 0.8), (0.3, -0.2), (0.0, -0.2), (0.0, 0.8),
                       (-0.3, 0.8), (-0.3, -0.2), (-0.6, -0.2)][::1], None),
        "NonPlanarOctagon": (4.1, _regular(8, 0.75, math.pi / 8), [0.15 * (-1) ** k for k in range(8)]),
    }


@scene("26_hard_ngons_concave", "N-gons and concave polygons", "hard case: polygons that are not triangles",
       "Single faces: a hexagon, a 10-vertex star, an L and a comb (concave), and a non-planar octagon. "
       "Blender triangulates them; flat shading lights each polygon once (centre, Newell normal).",
       modes=True, group="hard")
def _ngons(st: Stage):
    st.ortho_front()
    st.world((0.02, 0.02, 0.03))
    st.phong(ambient=1.0, shading={"mode": "flat"})
    colours = [(0.8, 0.35, 0.2), (0.9, 0.75, 0.2), (0.3, 0.7, 0.35), (0.25, 0.5, 0.85), (0.7, 0.35, 0.8)]
    for (name, (cx, outline, ys)), c in zip(ngon_shapes().items(), colours):
        verts = [(cx + x, 0.0 if ys is None else ys[k], z) for k, (x, z) in enumerate(outline)]
        me = st.pydata_mesh(name, verts, [tuple(range(len(verts)))])
        st.obj(name, me, st.material(name, ka=0.1, kd=c, ks=0.3, n=20))
    st.light("point", "Light", (-2.0, -6.0, 3.0), phong=white_light())


def _bowl_mesh(segments=48, bands=12, radius=1.4):
    """The lower half of a UV sphere (open at the equator), outward-facing: (verts, faces).
    Built here rather than by deleting half of a bmesh sphere, whose element order varies."""
    verts, faces = [], []
    for i in range(bands):  # polar angle from the equator (90 degrees) down, pole excluded
        t = math.pi / 2 + (math.pi / 2) * i / bands
        verts += [(radius * math.sin(t) * math.cos(2 * math.pi * j / segments),
                   radius * math.sin(t) * math.sin(2 * math.pi * j / segments), radius * math.cos(t))
                  for j in range(segments)]
    verts.append((0.0, 0.0, -radius))
    ring = lambda i, j: i * segments + j % segments  # noqa: E731
    for i in range(bands - 1):  # (theta, phi) -> (theta + d, phi) -> (theta + d, phi + d) -> (theta, phi + d)
        faces += [(ring(i, j), ring(i + 1, j), ring(i + 1, j + 1), ring(i, j + 1)) for j in range(segments)]
    pole = len(verts) - 1
    faces += [(ring(bands - 1, j), pole, ring(bands - 1, j + 1)) for j in range(segments)]
    return verts, faces


@scene("27_hard_open_mesh_inside", "Open meshes seen from inside (back faces)", "hard case: two-sided lighting",
       "A bowl (half sphere) and a tube without caps, seen from above: the inner surfaces are back faces, "
       "lit with the normal flipped toward the viewer (two-sided, like Blender's Geometry node).", group="hard")
def _open_inside(st: Stage):
    st.perspective((0.0, -5.5, 6.0), (0.0, 0.0, -0.3), lens=40.0)
    st.world((0.02, 0.02, 0.03))
    st.phong(ambient=0.1, shading={"two_sided": True})
    bowl = st.material("Bowl", ka=(0.8, 0.5, 0.3), kd=(0.8, 0.5, 0.3), ks=0.4, n=30)
    st.obj("Bowl", st.pydata_mesh("Bowl", *_bowl_mesh(), smooth=True), bowl, (-1.5, 0.0, 0.0))
    st.obj("Tube", st.cone_mesh(48, 0.8, 0.8, 1.6, caps=False), st.material(
        "Tube", ka=(0.3, 0.5, 0.8), kd=(0.3, 0.5, 0.8), ks=0.4, n=30), (1.6, 0.3, -0.4))
    st.light("point", "Light", (0.5, -1.0, 5.0), phong=white_light())


TINY = {"fan": {"x": -3.0, "radius": 1.2, "vertices": 4000},
        "grid": {"x": 0.0, "size": 1.6, "vertices": 201},
        "strip": {"x": 3.0, "size": (2.4, 1.6), "vertices": (2, 1600)}}


@scene("28_hard_tiny_sliver", "Tiny and sliver triangles", "hard case: rasterization",
       "Left: a disk of 4000 sliver triangles (a fan); middle: 80,000 triangles of 0.16 pixel; right: a "
       "rectangle of 3,198 triangles 0.03 pixel tall. Flat and evenly lit: any crack or double coverage "
       "would show.", group="hard")
def _tiny(st: Stage):
    st.ortho_front()
    st.world((0.0, 0.0, 0.0))
    st.phong(ambient=1.0)
    mat = st.material("Grey", ka=0.2, kd=0.6, ks=0.0)
    t = TINY
    fan = st.geometry_nodes("SliverFan", lambda tree: gn_fan(tree, t["fan"]["vertices"], t["fan"]["radius"]))
    grid = st.geometry_nodes("TinyGrid", lambda tree: gn_grid(tree, t["grid"]["size"], t["grid"]["size"],
                                                            t["grid"]["vertices"], t["grid"]["vertices"]))
    strip = st.geometry_nodes("SliverStrip", lambda tree: gn_grid(tree, *t["strip"]["size"], *t["strip"]["vertices"]))
    st.gn_obj("SliverFan", fan, mat, (t["fan"]["x"], 0.0, 0.0), FACE_CAMERA)
    st.gn_obj("TinyGrid", grid, mat, (t["grid"]["x"], 0.0, 0.0), FACE_CAMERA)
    st.gn_obj("SliverStrip", strip, mat, (t["strip"]["x"], 0.0, 0.0), FACE_CAMERA)
    st.light("directional", "Sun", (0.0, -5.0, 5.0), direction=(0.3, 1.0, -0.4), phong=white_light())
