"""Which GPU backend the test processes give Blender (imported first by tests/conftest.py).

Blender 5.x chooses Vulkan where a Vulkan driver exists; here that is Mesa's lavapipe. On it,
bpy 5.3's parallel shader compiler corrupts its heap now and then (a SIGSEGV in a shader
compilation thread, malloc_consolidate under gpu::Preprocessor's destructor, while EEVEE waits
for its shaders: 2 crashed processes of 38 running one EEVEE test, 0 of 40 on OpenGL; the crash
failed CI twice). The test processes therefore hide the Vulkan driver, so Blender picks its
OpenGL backend (llvmpipe as well); ``PHONG_TEST_GPU_BACKEND=vulkan`` keeps the machine's
default. tests/blender/test_gpu_backends.py renders EEVEE on both backends and checks that they agree,
so the results the suite proves on OpenGL hold for Vulkan too.
"""

from __future__ import annotations

import os

NO_VULKAN = "/nonexistent/phong-tests-no-vulkan-driver.json"
VULKAN_VARS = ("VK_ICD_FILENAMES", "VK_DRIVER_FILES")  # the Vulkan loader's driver lists (old, new)
SAVED = "PHONG_TESTS_SAVED_"  # + a variable's name: its value before the tests hid the driver
# (kept in the environment: pytest-xdist's workers inherit the hidden one)


def use_opengl_unless_asked() -> str:
    """Hide the Vulkan driver from this process and its children (unless
    PHONG_TEST_GPU_BACKEND=vulkan); returns the backend asked for."""
    wanted = os.environ.get("PHONG_TEST_GPU_BACKEND", "opengl").lower()
    if wanted not in ("opengl", "vulkan"):
        raise ValueError(f"PHONG_TEST_GPU_BACKEND={wanted!r}: opengl or vulkan")
    if wanted == "opengl":
        for v in VULKAN_VARS:
            if os.environ.get(v) != NO_VULKAN:
                os.environ[SAVED + v] = os.environ.get(v, "")
            os.environ[v] = NO_VULKAN
    return wanted


def env_for(backend: str) -> dict[str, str]:
    """This process's environment for a child Blender on ``backend`` ('OPENGL' or 'VULKAN')."""
    env = dict(os.environ)
    for v in VULKAN_VARS:
        if backend.upper() == "OPENGL":
            env[v] = NO_VULKAN
        elif env.get(SAVED + v):
            env[v] = env[SAVED + v]
        elif env.get(v) == NO_VULKAN or SAVED + v in env:
            env.pop(v, None)
    return env
