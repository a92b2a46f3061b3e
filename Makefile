# The README's two commands: `make demo` and `make test`. Both create .venv (Python 3.13,
# locked dependencies from requirements.lock) when it is missing or out of date; `make test`
# also creates one venv per Blender LTS release (bpy 4.5 and 4.2, Python 3.11, locked from
# requirements-bpy45.lock and requirements-bpy42.lock) and runs the Blender-facing tests there.

VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
# Python 3.13 (bpy 5.3.0 needs exactly 3.13): $PYTHON313 if set, else the pyenv interpreter,
# else a python3.13 on PATH that actually runs (the pyenv shim fails unless 3.13 is selected).
PYTHON313 ?= $(shell for p in /root/.pyenv/versions/3.13.*/bin/python3.13 $$(command -v python3.13 2>/dev/null); do \
                 "$$p" -c 'import sys; assert sys.version_info[:2] == (3, 13)' 2>/dev/null && { echo "$$p"; break; }; done)
# Python 3.11 (bpy 4.2 and 4.5 need exactly 3.11): $PYTHON311 if set, else pyenv's, else PATH's.
PYTHON311 ?= $(shell for p in /root/.pyenv/versions/3.11.*/bin/python3.11 $$(command -v python3.11 2>/dev/null); do \
                 "$$p" -c 'import sys; assert sys.version_info[:2] == (3, 11)' 2>/dev/null && { echo "$$p"; break; }; done)
OUT    ?= out/demo
JOBS   ?= auto

# The Blender LTS releases the Blender-facing tests also run on, one venv each (.venv-bpy45, ...).
LTS    := bpy45 bpy42
# The Blender-facing tests that run in a bpy module: parity, extraction, node setups, mapping, the
# bundled-scene cases, the deterministic render and the add-on's install-and-use. The main suite
# runs them on bpy 5.3, and tests/blender/test_blender_cli.py, test_addon_blender34.py and test_addon_ui.py
# on Debian's Blender 3.4.1 (`blender -b` and its UI).
BLENDER_TESTS := tests/blender/test_blender_parity.py tests/blender/test_blender_extract.py tests/blender/test_blender_nodes.py \
                 tests/blender/test_blender_mapping.py tests/blender/test_blender_library.py tests/blender/test_blender_render_setup.py \
                 tests/addon/test_addon_install.py

.PHONY: demo test venv venv-lts sysdeps lock clean $(LTS:%=test-%)

venv: $(STAMP)

venv-lts: $(LTS:%=.venv-%/.installed)

# A Blender LTS venv: Python 3.11, its lock, the checkout editable (pyproject.toml names the main
# venv's Python 3.13; the code runs on 3.11, which Debian's Blender 3.4 uses too).
.venv-%/.installed: requirements-%.lock pyproject.toml
	@test -n "$(PYTHON311)" || { echo "error: Python 3.11 not found; set PYTHON311=/path/to/python3.11" >&2; exit 1; }
	@test -x .venv-$*/bin/python || $(PYTHON311) -m venv .venv-$*
	.venv-$*/bin/python -m pip install --quiet --disable-pip-version-check --require-hashes -r requirements-$*.lock
	.venv-$*/bin/python -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation \
	    --ignore-requires-python -e .
	@touch $@

# System packages the tests use (Blender 3.4, OSMesa, Chromium, Xvfb): installed when root.
sysdeps:
	@scripts/system_deps.sh

$(STAMP): requirements.lock pyproject.toml
	@test -n "$(PYTHON313)" || { echo "error: Python 3.13 not found; set PYTHON313=/path/to/python3.13" >&2; exit 1; }
	@test -x $(PY) || $(PYTHON313) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check --require-hashes -r requirements.lock
	@# the project itself, editable (no dependencies: the lock has them; setuptools comes from the lock)
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	@touch $@

demo: $(STAMP)
	$(PY) scripts/demo.py --out $(OUT)

# numba compiles the core's loops once, into its cache beside phong_core/jit/, while the system
# packages and the LTS venvs install (on a fresh clone the loops are not compiled yet, and the
# suite's two workers would each compile them: about a minute of both cores).
test: $(STAMP)
	@$(PY) -m phong_core.jit.warmup > $(VENV)/jit-warmup.log 2>&1 & warm=$$!; \
	 $(MAKE) --no-print-directory sysdeps venv-lts; rc=$$?; wait $$warm; cat $(VENV)/jit-warmup.log; exit $$rc
	$(PY) -m pytest -n $(JOBS) tests
	@$(MAKE) --no-print-directory $(LTS:%=test-%)

# The Blender-facing tests on one LTS release (make test-bpy45, make test-bpy42)
$(LTS:%=test-%): test-%: .venv-%/.installed
	@.venv-$*/bin/python -c 'import bpy; print("Blender-facing tests on Blender", bpy.app.version_string)'
	.venv-$*/bin/python -m pytest -n $(JOBS) $(BLENDER_TESTS)

# Re-resolve requirements.in into requirements.lock, and each requirements-bpyXY.in (Python 3.11)
# into its lock (needs the registry; uv comes from the venv).
lock: $(STAMP)
	$(PY) -m pip install --quiet uv
	$(VENV)/bin/uv pip compile requirements.in --generate-hashes --python-version 3.13 \
	    --python-platform x86_64-unknown-linux-gnu -o requirements.lock
	for v in $(LTS); do $(VENV)/bin/uv pip compile requirements-$$v.in --generate-hashes --python-version 3.11 \
	    --python-platform x86_64-unknown-linux-gnu -o requirements-$$v.lock || exit 1; done

clean:
	rm -rf out .pytest_cache
