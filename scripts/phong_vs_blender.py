"""The study docs/phong-vs-blender.md: Phong parameters fitted to Blender's own shading (phong_tools.studies.fit_study).

    .venv/bin/python scripts/phong_vs_blender.py              # both engines, the whole grid
    .venv/bin/python scripts/phong_vs_blender.py --quick      # one base colour
"""

from phong_tools.studies.fit_study import main

if __name__ == "__main__":
    raise SystemExit(main())
