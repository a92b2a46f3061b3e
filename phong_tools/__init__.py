"""phong_tools: the project's tooling around the core (phong_core) and the add-on (phong_compare).

The product, what a user runs:

- ``batch``: the batch comparison of .blend files (workers, sandbox, native comparison, fits,
  report, merge and resume);
- ``scenes``: the bundled scene library (blend_scenes/) and its generator;
- ``plugin``: the pytest plugin (``pytest --phong-scenes DIR``, the ``phong_compare`` fixture);
- ``extract`` and ``demo``: extraction of one .blend into a core scene file, and ``make demo``;
- ``cli``: the ``phong`` command and its subcommands.

The rigs, which check and measure the product (the product never imports them):

- ``oracles``: independent renderers and references (Mesa's fixed-function GL, closed-form
  equations, parity and precision probes against Blender, the stability cases);
- ``bench``: benchmarks (core speed against error, batch throughput, fog culling, the engine);
- ``studies``: the scripts that write docs/ and its figures;
- ``packaging``: the add-on's zips, screenshots and GUI drivers.

``scripts/`` holds only short entry points (and what ``blender -b --python`` needs); tests import
these modules too (never the reverse: nothing here imports ``tests``). Blender is reached through
the add-on's pipeline module (``phong_compare.pipeline``), never by rewriting its stages.
"""
