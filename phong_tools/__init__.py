"""phong_tools: what the scripts/ entry points run, as importable modules.

The batch comparison and its report, the benchmarks, the scene library, the parity and
robustness studies, figure generation and add-on packaging. ``scripts/`` holds only short entry
points that call ``main()`` here; tests import these modules too (never the reverse: nothing
here imports ``tests``). Blender is reached through the add-on's pipeline module
(``phong_compare.pipeline``), never by rewriting its stages.
"""
