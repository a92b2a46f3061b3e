"""phong_core: the Phong illumination model of the course as a numpy renderer.

No Blender here: this package reads a scene file (``scenefile``), renders it
(``render``) and writes images (``imageio``). Typical use::

    import phong_core as pc
    scene = pc.load_scene("scene.json")
    result = pc.render(scene, shading="gouraud", spp=4)
    pc.write_image("out.exr", result.rgba, scene.color_space)
"""

from .memory import retain_freed_memory
from .render import Renderer, RenderResult, RenderSettings, render
from .scene import Camera, Fog, Light, Material, Mesh, Render, Scene, Shading, Texture
from .scenefile import SceneError, load_scene, save_scene

__version__ = "0.1.0"


def read_image(path):
    """See ``imageio.read_image`` (OpenImageIO is imported only when images are used)."""
    from .imageio import read_image as _read

    return _read(path)


def write_image(path, rgba, color_space="Linear Rec.709"):
    """See ``imageio.write_image``."""
    from .imageio import write_image as _write

    return _write(path, rgba, color_space)


__all__ = [
    "Camera", "Fog", "Light", "Material", "Mesh", "Render", "Scene", "Shading", "Texture",
    "SceneError", "load_scene", "save_scene", "render", "Renderer", "RenderResult",
    "RenderSettings", "read_image", "write_image", "retain_freed_memory", "__version__",
]
