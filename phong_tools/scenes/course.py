"""Course figures (slides 3 and 4.1): the reflection terms one by one, their sum, the slides'
OpenGL example, and flat, Gouraud and Phong shading.

    01_ambient_only  02_diffuse_kd_sweep  03_diffuse_ambient_kd_sweep  04_specular_n_sweep
    05_phong_sum  06_course_gl_example  07_shading_spheres  08_shading_suzanne
    09_gouraud_missed_highlight  10_vertex_normals_mean_vs_angle
"""

from __future__ import annotations

import math

from .builder import Stage
from .layout import ROW4_X, ROW5_X, ROW_LIGHT_DIR, sphere_row, white_light
from .registry import scene


@scene("01_ambient_only", "Ambient reflection only", "3.1.1 Réflexion ambiante",
       "Ia = Isa Ka: every object is one flat colour and its shape disappears, wherever the light is.")
def _ambient_only(st: Stage):
    st.perspective((0.0, -11.0, 3.0), (0.0, 0.0, 0.2), lens=45.0)
    st.world((0.02, 0.02, 0.02))
    st.phong(ambient=1.0)
    mats = [st.material(n, ka=c, kd=0.0, ks=0.0) for n, c in
            (("Orange", (0.8, 0.35, 0.2)), ("Blue", (0.2, 0.45, 0.8)), ("Green", (0.3, 0.7, 0.3)))]
    st.sphere("Sphere", mats[0], (-2.4, 0.0, 0.0), 48, 24, 1.0)
    st.obj("Cube", st.cube_mesh(1.6), mats[1], (0.0, 0.5, 0.0), (math.radians(20), 0.0, math.radians(35)))
    st.obj("Cone", st.cone_mesh(32, 1.0, 0.0, 2.0), mats[2], (2.4, 0.0, 0.0))
    st.light("point", "Light", (3.0, -4.0, 5.0), phong=white_light())


@scene("02_diffuse_kd_sweep", "Diffuse only, increasing Kd", "3.1.2 Réflexion diffuse seule (Ka = 0)",
       "Id = Isd Kd cos(theta), Lambert's law: five spheres with Kd 0.2 to 1.0 and Ka = 0; the "
       "unlit side is black.")
def _diffuse_sweep(st: Stage):
    st.ortho_front()
    st.world((0.0, 0.0, 0.0))
    st.phong(ambient=0.0)
    mats = [st.material(f"Kd{kd:.1f}", ka=0.0, kd=kd, ks=0.0) for kd in (0.2, 0.4, 0.6, 0.8, 1.0)]
    sphere_row(st, mats, ROW5_X)
    st.light("directional", "Sun", (0.0, -5.0, 5.0), direction=ROW_LIGHT_DIR, phong=white_light())


@scene("03_diffuse_ambient_kd_sweep", "Diffuse + ambient, increasing Kd", "3.1.2 Réflexion diffuse + ambiante",
       "I = Isa Ka + Isd Kd cos(theta): the same sweep with Ka = 0.2 under Ia = 1; the unlit side "
       "keeps the ambient colour.")
def _diffuse_ambient_sweep(st: Stage):
    st.ortho_front()
    st.world((0.0, 0.0, 0.0))
    st.phong(ambient=1.0)
    mats = [st.material(f"Kd{kd:.2f}", ka=0.2, kd=kd, ks=0.0) for kd in (0.15, 0.3, 0.45, 0.6, 0.75)]
    sphere_row(st, mats, ROW5_X)
    st.light("directional", "Sun", (0.0, -5.0, 5.0), direction=ROW_LIGHT_DIR, phong=white_light())


@scene("04_specular_n_sweep", "Specular, increasing n", "3.1.3 Réflexion spéculaire (on augmente n)",
       "Is = Iss Ks (cos alpha)^n with n = 1, 5, 20, 100, 1000: the highlight shrinks toward a mirror "
       "reflection of the light.")
def _specular_sweep(st: Stage):
    st.ortho_front()
    st.world((0.0, 0.0, 0.0))
    st.phong(ambient=1.0)
    mats = [st.material(f"n{n}", ka=0.1, kd=(0.35, 0.35, 0.45), ks=0.6, n=n) for n in (1, 5, 20, 100, 1000)]
    sphere_row(st, mats, ROW5_X)
    st.light("directional", "Sun", (0.0, -5.0, 5.0), direction=ROW_LIGHT_DIR, phong=white_light())


@scene("05_phong_sum", "The final Phong equation: I = Ia + Id + Is", "3.2 Modèle de Phong final",
       "Ambient, diffuse and specular parts of one material on three spheres, and their sum on the "
       "fourth (orthographic view, so the spheres are pixel-for-pixel comparable).")
def _phong_sum(st: Stage):
    st.ortho_front()
    st.world((0.0, 0.0, 0.0))
    st.phong(ambient=1.0)
    ka, kd, ks, n = (0.25, 0.12, 0.05), (0.6, 0.3, 0.1), 0.5, 30
    mats = [st.material("Ambient", ka=ka, kd=0.0, ks=0.0, n=n), st.material("Diffuse", ka=0.0, kd=kd, ks=0.0, n=n),
            st.material("Specular", ka=0.0, kd=0.0, ks=ks, n=n), st.material("Sum", ka=ka, kd=kd, ks=ks, n=n)]
    sphere_row(st, mats, ROW4_X)
    st.light("directional", "Sun", (0.0, -5.0, 5.0), direction=ROW_LIGHT_DIR, phong=white_light())


@scene("06_course_gl_example", "The slides' OpenGL light and material code", "4.2 / 4.3 Sources lumineuses, matériaux",
       "LIGHT0 from the slides: diffuse and specular (1, 0.2, 0.2), ambient (0.5, 0.5, 0.5), point light at "
       "GL_POSITION (0, 0, 20, 1) in eye space (behind the camera); MatSpec 1, shininess 5. Left: the course's "
       "default material (Ka 0, Kd 1), black at the rim; right: OpenGL's (Ka 0.2, Kd 0.8), lifted by the "
       "light's ambient part 0.5 x 0.2 = 0.1 everywhere.")
def _gl_example(st: Stage):
    st.perspective((0.0, -8.0, 0.0), (0.0, 0.0, 0.0), lens=50.0)
    st.world((0.0, 0.0, 0.0))
    st.phong(ambient=0.0)
    st.sphere("CourseDefaults", st.material("CourseDefaults", ka=0.0, kd=1.0, ks=1.0, n=5), (-1.2, 0.0, 0.0))
    st.sphere("OpenGLDefaults", st.material("OpenGLDefaults", ka=0.2, kd=0.8, ks=1.0, n=5), (1.2, 0.0, 0.0))
    # GL_POSITION (0, 0, 20, 1) is in eye space: 20 units behind the camera along its +Z axis.
    st.light("point", "LIGHT0", (0.0, -28.0, 0.0), phong={"ambient": 0.5, "diffuse": (1.0, 0.2, 0.2),
                                                         "specular": (1.0, 0.2, 0.2)})


@scene("07_shading_spheres", "Flat, Gouraud and Phong shading on low- and high-poly spheres",
       "4 / 4.1 Interpolation de Gouraud et de Phong",
       "A 10x5 sphere next to a 64x32 one. Flat: one colour per face and Mach bands along the edges; "
       "Gouraud: smooth, but the highlight smears across the big faces; Phong: the highlight is round "
       "on both.", modes=True)
def _shading_spheres(st: Stage):
    st.perspective((0.0, -7.0, 1.5), (0.0, 0.0, 0.0), lens=50.0)
    st.world((0.02, 0.02, 0.03))
    st.phong(ambient=0.15, shading={"mode": "gouraud"})
    mat = st.material("Red", ka=(0.7, 0.25, 0.2), kd=(0.7, 0.25, 0.2), ks=0.6, n=40)
    st.sphere("LowPoly", mat, (-1.2, 0.0, 0.0), 10, 5, 1.0)
    st.sphere("HighPoly", mat, (1.2, 0.0, 0.0), 64, 32, 1.0)
    st.light("point", "Light", (-2.0, -5.0, 4.0), phong=white_light())


@scene("08_shading_suzanne", "Flat, Gouraud and Phong shading on Suzanne", "4 / 4.1 Interpolation de Gouraud et de Phong",
       "Blender's monkey (500 faces, smooth): facets and Mach bands in flat shading, highlights that "
       "Gouraud blurs or loses and Phong keeps.", modes=True)
def _shading_suzanne(st: Stage):
    st.perspective((0.0, -5.0, 0.6), (0.0, 0.0, 0.1), lens=50.0)
    st.world((0.02, 0.02, 0.03))
    st.phong(ambient=0.1, shading={"mode": "phong"})
    st.monkey("Suzanne", st.material("Gold", ka=(0.8, 0.6, 0.2), kd=(0.8, 0.6, 0.2), ks=0.7, n=60),
              rotation=(0.0, 0.0, math.radians(-20)))
    st.light("point", "Key", (-3.0, -4.0, 3.0), phong=white_light())
    st.light("point", "Fill", (4.0, -2.0, 1.0), phong={"diffuse": 0.3, "specular": 0.3})


# Mirror point of the missed-highlight scene: where the reflection of the light reaches the eye.
MISSED_EYE = (0.0, -6.0, 3.0)
MISSED_POINT = (1.2, 0.3, 0.0)
MISSED_TRIANGLE = ((-3.0, -1.0, 0.0), (3.0, -1.0, 0.0), (0.0, 4.0, 0.0))


@scene("09_gouraud_missed_highlight", "A highlight inside one large triangle", "4.1.2 Interpolation de Phong",
       "One triangle with the light's mirror reflection well inside it: Phong shading shows the highlight, "
       "Gouraud interpolates the dark corner colours and misses it (\"permet de calculer les effets "
       "spéculaires contenus dans une facette, contrairement au lissage de Gouraud\").", modes=True)
def _missed_highlight(st: Stage):
    st.perspective(MISSED_EYE, (0.0, 0.8, 0.0), lens=26.0)
    st.world((0.02, 0.02, 0.03))
    st.phong(ambient=0.2, shading={"mode": "phong"})
    st.obj("Triangle", st.pydata_mesh("Triangle", MISSED_TRIANGLE, [(0, 1, 2)]),
           st.material("Blue", ka=(0.2, 0.3, 0.5), kd=(0.2, 0.3, 0.5), ks=0.8, n=60))
    # Light on the mirror ray: the eye's direction from the point, reflected about the normal +Z.
    e = [a - b for a, b in zip(MISSED_EYE, MISSED_POINT)]
    k = 0.5
    st.light("point", "Light", (MISSED_POINT[0] - k * e[0], MISSED_POINT[1] - k * e[1], MISSED_POINT[2] + k * e[2]),
             phong=white_light())


def _triangulated_cube():
    """A unit cube whose quads are split so that each corner touches one or two triangles of each
    face: the mean of the adjacent face normals (the course) is tilted, Blender's angle-weighted
    normal is not."""
    v = [(x, y, z) for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)]
    idx = {p: i for i, p in enumerate(v)}
    quads = []
    for axis in range(3):
        for s in (-0.5, 0.5):
            a, b = [k for k in range(3) if k != axis]
            corners = []
            for u, w in ((-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)):
                p = [0.0] * 3
                p[axis], p[a], p[b] = s, u, w
                corners.append(idx[tuple(p)])
            normal = [0.0] * 3
            normal[axis] = s
            # order the quad CCW seen from outside (right-handed a x b along +axis?)
            ax, bx = [0.0] * 3, [0.0] * 3
            ax[a], bx[b] = 1.0, 1.0
            cross = (ax[1] * bx[2] - ax[2] * bx[1], ax[2] * bx[0] - ax[0] * bx[2], ax[0] * bx[1] - ax[1] * bx[0])
            if sum(c * n for c, n in zip(cross, normal)) < 0:
                corners.reverse()
            quads.append(corners)
    tris = []
    for q in quads:  # always split from the quad's first corner: corners get 2, 1, 2, 1 triangles
        tris += [(q[0], q[1], q[2]), (q[0], q[2], q[3])]
    return v, tris


def _mean_face_normals(verts, tris):
    """Per vertex: the normalized mean of the unit normals of its triangles (course 4.1.1)."""
    acc = [[0.0, 0.0, 0.0] for _ in verts]
    for t in tris:
        p0, p1, p2 = (verts[i] for i in t)
        e1 = [p1[k] - p0[k] for k in range(3)]
        e2 = [p2[k] - p0[k] for k in range(3)]
        n = (e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0])
        ln = math.sqrt(sum(c * c for c in n))
        for i in t:
            for k in range(3):
                acc[i][k] += n[k] / ln
    out = []
    for a in acc:
        ln = math.sqrt(sum(c * c for c in a))
        out.append(tuple(c / ln for c in a))
    return out


CUBE_SIZE = 1.5


@scene("10_vertex_normals_mean_vs_angle", "Vertex normals: mean of face normals vs Blender's angle weighting",
       "4.1.1 Normale d'un sommet = moyenne des normales des polygones",
       "Two smooth triangulated cubes. Left: custom normals set to the course's mean of the adjacent "
       "triangle normals, tilted toward the faces split into more triangles; right: Blender's "
       "angle-weighted normals, symmetric at every corner.")
def _vertex_normals(st: Stage):
    st.perspective((0.0, -7.0, 2.0), (0.0, 0.0, 0.0), lens=50.0)
    st.world((0.02, 0.02, 0.03))
    st.phong(ambient=0.1)
    verts, tris = _triangulated_cube()
    verts = [tuple(CUBE_SIZE * c for c in p) for p in verts]
    rot = (math.radians(-35.0), 0.0, math.radians(40.0))
    mat = st.material("Grey", ka=0.7, kd=0.7, ks=0.5, n=25)
    mean = st.pydata_mesh("CubeCourseNormals", verts, tris, smooth=True)
    normals = _mean_face_normals(verts, tris)
    if hasattr(mean, "use_auto_smooth"):  # Blender < 4.1: custom normals need auto smooth
        mean.use_auto_smooth = True
        mean.auto_smooth_angle = math.pi
    mean.normals_split_custom_set([normals[lv.vertex_index] for lv in mean.loops])
    angle = st.pydata_mesh("CubeBlenderNormals", verts, tris, smooth=True)
    st.obj("CourseMeanNormals", mean, mat, (-1.4, 0.0, 0.0), rot)
    st.obj("BlenderAngleNormals", angle, mat, (1.4, 0.0, 0.0), rot)
    st.light("point", "Light", (-3.0, -5.0, 4.0), phong=white_light())
