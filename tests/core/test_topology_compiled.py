"""The compiled closed-mesh test (phong_core/jit/topology.py) against the numpy reference
(geometry.closed_orientation, a sort of the edge keys) and the search-based form of
tests/core/test_geometry.py (its own components by breadth-first search): the same answer on
every case there (spheres, inverted, holes, doubled faces, flipped parts, repeated vertices,
odd counts, random soups), on vertices of high valence (the poles of a 64-segment sphere: the
compiled pass sorts those buckets another way than the short ones) and on the benchmark scene.
The bundled scenes' closed meshes are compared in tests/core/test_backend_numba.py."""

from __future__ import annotations

import numpy as np
import pytest

from phong_core import geometry
from phong_core.builders import benchmark_scene, uv_sphere
from phong_core.jit import topology
from phong_core.render import Renderer
from tests.core.test_geometry import closed_cases, reference_closed_orientation


def compiled(P, T) -> int:
    return int(topology.closed_orientation(np.ascontiguousarray(P, dtype=np.float64),
                                           np.ascontiguousarray(T, dtype=np.int64)))


def valence_cases():
    s = uv_sphere(1.0, 64, 8)  # the poles: 64 out-edges each
    P, T = s.positions, s.triangles
    yield "poles", P, T
    yield "poles inverted", P, T[:, ::-1]
    yield "a pole's face doubled", P, np.concatenate([T, T[:2]])
    yield "a pole's face flipped", P, np.concatenate([T[1:], T[:1, ::-1]])
    yield "a pole's face missing", P, np.concatenate([T[2:], T[:0]])


CASES = list(closed_cases()) + list(valence_cases())


@pytest.mark.parametrize("name,P,T", CASES, ids=[c[0] for c in CASES])
def test_the_compiled_test_answers_as_the_reference(name, P, T):
    want = reference_closed_orientation(P, T) if T.shape[0] % 2 == 0 else 0
    assert geometry.closed_orientation(P, T) == want
    assert compiled(P, T) == want


def test_the_benchmark_scenes_mesh_is_closed_for_both():
    mesh = benchmark_scene(128, 64, 64, 36).meshes[0]
    assert geometry.closed_orientation(mesh.positions, mesh.triangles) == 1
    assert compiled(mesh.positions, mesh.triangles) == 1


def test_the_renderer_finds_the_same_closed_meshes_with_each_backend():
    scene = benchmark_scene(64, 32, 64, 36)
    a, b = Renderer(scene, "numpy"), Renderer(scene, "numba")
    assert a.hidden_faces.backend == "numpy" and b.hidden_faces.backend == "numba"
    assert a.hidden_faces.closed_meshes() == b.hidden_faces.closed_meshes() != []
    assert np.array_equal(a.render(shading="phong").rgba, b.render(shading="phong").rgba)
