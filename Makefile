# The README's two commands: `make demo` and `make test`. Both create .venv (Python 3.13,
# locked dependencies from requirements.lock) when it is missing or out of date.

VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
# Python 3.13 (bpy 5.3.0 needs exactly 3.13): $PYTHON313 if set, else the pyenv interpreter,
# else a python3.13 on PATH that actually runs (the pyenv shim fails unless 3.13 is selected).
PYTHON313 ?= $(shell for p in /root/.pyenv/versions/3.13.*/bin/python3.13 $$(command -v python3.13 2>/dev/null); do \
                 "$$p" -c 'import sys; assert sys.version_info[:2] == (3, 13)' 2>/dev/null && { echo "$$p"; break; }; done)
OUT    ?= out/demo
JOBS   ?= auto

.PHONY: demo test venv sysdeps lock clean

venv: $(STAMP)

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

test: $(STAMP) sysdeps
	$(PY) -m pytest -n $(JOBS) tests

# Re-resolve requirements.in into requirements.lock (needs the registry; uv comes from the venv).
lock: $(STAMP)
	$(PY) -m pip install --quiet uv
	$(VENV)/bin/uv pip compile requirements.in --generate-hashes --python-version 3.13 \
	    --python-platform x86_64-unknown-linux-gnu -o requirements.lock

clean:
	rm -rf out .pytest_cache
