import os, runpy
runpy.run_path(os.path.join(os.path.dirname(os.path.abspath(__file__)), "blender_bootstrap.py"))

# Probe where Blender's renderers round: the evidence behind docs/blender-parity.md
# (the probes: phong_tools/oracles/precision_probe.py).
#
#     python scripts/blender_precision_probe.py [--out out/precision]          (bpy module)
#     blender -b --factory-startup -P scripts/blender_precision_probe.py -- --no-eevee   (e.g. 3.4)
#
# A real Blender runs this file with -P, so it starts with the project's bootstrap
# (blender_bootstrap.py) and holds nothing else.

import sys  # noqa: E402 - after the bootstrap

from phong_tools.oracles.precision_probe import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
