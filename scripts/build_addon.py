#!/usr/bin/env python3
"""Build the installable add-on zips into dist/ (phong_tools.packaging.addon_build).

    .venv/bin/python scripts/build_addon.py [--out dist] [--wheel-dir DIR] [--blender-ext PATH]
"""

import sys

from phong_tools.packaging.addon_build import main

if __name__ == "__main__":
    sys.exit(main())
