"""The test session's set-up: Blender's GPU backend (tests/support/gpu_backend.py says why), chosen
before any test module imports bpy."""

from tests.support.gpu_backend import use_opengl_unless_asked

use_opengl_unless_asked()
