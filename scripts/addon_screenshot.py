import os, runpy
runpy.run_path(os.path.join(os.path.dirname(os.path.abspath(__file__)), "blender_bootstrap.py"))

# Screenshot of the add-on in Blender's UI for docs/addon.md (phong_tools/packaging/addon_screenshot.py).
#
#     .venv/bin/python scripts/addon_screenshot.py [--out docs/img/addon-compare.png] [--blender blender]
#
# The driver runs this file again inside a real Blender with -P (`-- prepare|shoot ...`), so it
# starts with the project's bootstrap (blender_bootstrap.py) and holds nothing else.

import sys  # noqa: E402 - after the bootstrap

from phong_tools.packaging.addon_screenshot import IN_BLENDER, blender_main, outside_main  # noqa: E402

if __name__ == "__main__":
    if IN_BLENDER:
        blender_main()  # returns: Blender's UI then runs the steps' timers
    else:
        sys.exit(outside_main())
