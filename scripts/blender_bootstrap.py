"""The project's one bootstrap: make this checkout importable inside a Blender executable.

The project's own Python (.venv) has ``phong_core``, ``phong_tools`` and ``phong_compare``
installed (``make venv`` installs the checkout in editable mode), so nothing else needs a path.
A Blender executable runs its own Python, which knows neither the checkout nor the venv. Every
script that such a Blender runs with ``-P`` (``blender -b -P scripts/blender_worker.py -- ...``)
therefore starts with these two lines, and only those scripts do::

    import os, runpy
    runpy.run_path(os.path.join(os.path.dirname(os.path.abspath(__file__)), "blender_bootstrap.py"))

(tests/ children name this file from their own folder). Here the checkout and ``addon/`` are
appended to ``sys.path`` when their packages are not importable already (appended: an installed
copy wins). The add-on itself never edits ``sys.path``: as an extension it is self-contained.
"""

import importlib.util
import os
import sys

_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

for _package, _folder in (("phong_core", _ROOT), ("phong_tools", _ROOT),
                          ("phong_compare", os.path.join(_ROOT, "addon"))):
    if importlib.util.find_spec(_package) is None and _folder not in sys.path:
        sys.path.append(_folder)
