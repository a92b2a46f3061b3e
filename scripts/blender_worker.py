"""The Blender half of one batch task: extract a .blend's scene and render it with Blender.

Runs under the bpy module or a real Blender, one process per .blend (a crash or a leak in one
file cannot take the batch down):

    python scripts/blender_worker.py TASK.json
    blender -b --factory-startup -P scripts/blender_worker.py -- TASK.json

TASK.json: {"blend": path, "out": dir, "engines": [...], "shadings": [...],
            "resolution": [w, h] | null, "scale": float | null}
Writes into ``out``: scene.json + scene.npz (the extracted core scene), one
``<engine>-<shading>/blender.npz`` per run (every mode from one render per engine; the batch
writes it out as blender.exr), ``<engine>-surface.npz`` (which object and polygon
each pixel shows; Blender 4.2+), and worker.json (what happened, timings, the skipped list,
per-run errors): phong_compare.pipeline.run_task. The .blend is opened with Python scripts
disabled and never saved. Exit code 0 when worker.json was written (even if some runs failed),
1 otherwise.
"""

import os, runpy  # noqa: E401 - the project's bootstrap (scripts/blender_bootstrap.py)
runpy.run_path(os.path.join(os.path.dirname(os.path.abspath(__file__)), "blender_bootstrap.py"))

from phong_tools.batch.worker import main  # noqa: E402

if __name__ == "__main__":
    main()
