"""The scene library's session fixture: every committed .blend extracted once by the bpy module."""

from __future__ import annotations

import pytest

from phong_core import load_scene
from tests.scenes.scene_library import LIBRARY, extract_all


@pytest.fixture(scope="session")
def library(tmp_path_factory):
    """{name: (core scene, facts)} for every committed file, extracted by the bpy module."""
    blends = sorted(LIBRARY.glob("*.blend"))
    out = tmp_path_factory.mktemp("extracted")
    facts = extract_all(blends, out)
    return {name: (load_scene(out / name / "scene.json"), facts[name]) for name in facts}
