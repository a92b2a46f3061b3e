import os, runpy
runpy.run_path(os.path.join(os.path.dirname(os.path.abspath(__file__)), "blender_bootstrap.py"))

# Generate the scene library blend_scenes/ (the scenes, builder and publishing: phong_tools/scenes).
#
#     python scripts/make_scenes.py --blender /usr/bin/blender   files saved by that Blender (3.4)
#     python scripts/make_scenes.py                              files saved by the bpy module (5.3)
#     blender -b --factory-startup -P scripts/make_scenes.py -- [options]
#     python scripts/make_scenes.py --help                       every option
#
# A real Blender runs this file with -P, so it starts with the project's bootstrap
# (blender_bootstrap.py) and holds nothing else.

from phong_tools.scenes.cli import run  # noqa: E402 - after the bootstrap

if __name__ == "__main__":
    run()
