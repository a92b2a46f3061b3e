"""Which GPU backend Blender gets: OpenGL where Vulkan's only device is a CPU driver.

Blender 5.x takes Vulkan where a Vulkan driver exists. Where the only one is a CPU driver
(Mesa's lavapipe, SwiftShader), bpy 5.3's EEVEE crashes now and then on it (heap corruption
while compiling shaders: "corrupted size vs. prev_size", signal 11), while its OpenGL backend on
llvmpipe works. A process cannot switch the backend once Blender's GPU module has started, so
the choice is made for child processes, before they start: the Vulkan loader is given a driver
list that does not exist (VK_ICD_FILENAMES and VK_DRIVER_FILES), Blender finds no Vulkan device
and takes OpenGL. That works for the bpy module and for ``blender -b`` alike (the binary's
``--gpu-backend`` option does not exist in the bpy module, nor in Blender before 4.x).

    choose(requested='auto', env=None) -> (backend, reason)   'opengl' | 'vulkan'
    env_for(backend, env=None) -> dict    a child's environment for that backend
    vulkan_cpu_only(env=None, icd_dirs=None, dev='/dev') -> bool | None
                                          True: every Vulkan driver is a CPU driver and no GPU
                                          device node exists; None: no Vulkan driver at all
    in_blender_note() -> str | None       inside a running Blender (the add-on): where it runs
                                          Vulkan on a CPU device, sets the preference to OpenGL
                                          (from the next start) and says so

No bpy at import: the batch and the pytest plugin use this outside Blender.
"""

from __future__ import annotations

import glob
import json
import os

NO_VULKAN = "/nonexistent/phong-no-vulkan-driver.json"
VULKAN_VARS = ("VK_ICD_FILENAMES", "VK_DRIVER_FILES")  # the Vulkan loader's driver lists (old, new name)
CPU_DRIVERS = ("lvp", "lavapipe", "swiftshader")  # in a driver library's file name
BACKENDS = ("auto", "opengl", "vulkan")
ICD_DIRS = ("/etc/vulkan/icd.d", "/usr/local/share/vulkan/icd.d", "/usr/share/vulkan/icd.d")
SAVED = "PHONG_SAVED_"  # + a variable's name: its value before the Vulkan driver was hidden


def _icd_files(env, icd_dirs) -> list[str]:
    for var in ("VK_DRIVER_FILES", "VK_ICD_FILENAMES"):
        listed = env.get(var)
        if listed:
            return [p for p in listed.split(os.pathsep) if p]
    dirs = list(icd_dirs) if icd_dirs is not None else [
        *[os.path.join(d, "vulkan/icd.d") for d in env.get("XDG_DATA_DIRS", "").split(os.pathsep) if d], *ICD_DIRS]
    files = []
    for d in dirs:
        files += sorted(glob.glob(os.path.join(d, "*.json")))
    return files


def _library(path: str) -> str | None:
    try:
        with open(path, encoding="utf-8") as f:
            return str(json.load(f)["ICD"]["library_path"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def vulkan_cpu_only(env=None, icd_dirs=None, dev: str = "/dev") -> bool | None:
    """True when every Vulkan driver the loader would find is a CPU driver, or the GPU drivers
    have no device to drive (no /dev/dri/renderD*, no /dev/nvidia*): then Vulkan's only
    device is a CPU. None when no driver is found at all (Blender takes OpenGL by itself)."""
    env = os.environ if env is None else env
    libs = [lib for lib in (_library(p) for p in _icd_files(env, icd_dirs)) if lib]
    if not libs:
        return None
    cpu = [lib for lib in libs if any(k in os.path.basename(lib).lower() for k in CPU_DRIVERS)]
    if not cpu:
        return False
    if len(cpu) == len(libs):
        return True
    gpu_nodes = glob.glob(os.path.join(dev, "dri", "renderD*")) + glob.glob(os.path.join(dev, "nvidia[0-9]*"))
    return not gpu_nodes


def choose(requested: str = "auto", env=None) -> tuple[str, str]:
    """(backend, reason) for ``requested`` ('auto', 'opengl' or 'vulkan')."""
    requested = str(requested).lower()
    if requested not in BACKENDS:
        raise ValueError(f"GPU backend {requested!r}: auto, opengl or vulkan")
    if requested != "auto":
        return requested, f"{requested} (asked for)"
    env = os.environ if env is None else env
    if any(env.get(v) == NO_VULKAN for v in VULKAN_VARS):
        return "opengl", "opengl (the Vulkan driver is hidden from this process)"
    cpu = vulkan_cpu_only(env)
    if cpu:
        return "opengl", "opengl (auto: Vulkan's only device here is a CPU driver, on which EEVEE crashes)"
    if cpu is None:
        return "opengl", "opengl (auto: no Vulkan driver here)"
    return "vulkan", "vulkan (auto: a GPU Vulkan driver is present; Blender's default)"


def env_for(backend: str, env=None) -> dict:
    """A copy of ``env`` (default: this process's) for a child Blender on ``backend``."""
    env = dict(os.environ if env is None else env)
    for v in VULKAN_VARS:
        if backend == "opengl":
            if env.get(v) != NO_VULKAN:
                env[SAVED + v] = env.get(v, "")
            env[v] = NO_VULKAN
        elif env.get(v) == NO_VULKAN:
            saved = env.get(SAVED + v) or env.get("PHONG_TESTS_SAVED_" + v)
            if saved:
                env[v] = saved
            else:
                env.pop(v, None)
    return env


def in_blender_note() -> str | None:
    """Inside a running Blender: when it runs Vulkan on a CPU device, set the GPU backend
    preference to OpenGL (it takes effect at the next start) and return a note saying so."""
    try:
        import bpy  # noqa: PLC0415
        import gpu  # noqa: PLC0415

        backend = gpu.platform.backend_type_get()
        device = gpu.platform.device_type_get()
    except (ImportError, AttributeError, RuntimeError, SystemError):
        return None
    if backend != "VULKAN" or device not in ("SOFTWARE", "CPU"):
        return None
    system = bpy.context.preferences.system
    if getattr(system, "gpu_backend", None) == "OPENGL":
        return None
    try:
        system.gpu_backend = "OPENGL"
    except (TypeError, ValueError, AttributeError):
        return None
    return ("Blender runs Vulkan on a CPU driver, where EEVEE crashes now and then: the GPU backend preference "
            "is set to OpenGL from the next start (Preferences > System > GPU Backend)")
