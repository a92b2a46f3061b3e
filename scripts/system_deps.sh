#!/usr/bin/env bash
# The system packages the tests need beyond Python (called by `make test`).
# As root with apt-get, missing ones are installed; otherwise the command to run is printed
# and the tests that need them fail with a message naming the package.
#
# blender + python3-numpy: real `blender -b` tests (Debian 12 ships Blender 3.4.1)
# libosmesa6: legacy OpenGL on the CPU for the Mesa parity tests
# chromium: the batch report is checked in a real headless browser
# xvfb: the add-on's panels and Image Editor are checked in Blender 3.4's real UI (xvfb-run)
# xdotool: clicks and key presses on that display (the sidebar's tab, Esc during a Compare)
# slurm-wlm + munge: docs/batch.md's Slurm array example runs on a one-node cluster the test starts
# parallel: the README's GNU parallel example, with local job slots
# bubblewrap: the batch's Blender workers run sandboxed (and tests check the sandbox holds)
# mesa-vulkan-drivers: Vulkan on the CPU (lavapipe), Blender 5.x's default GPU backend, checked
#   against its OpenGL backend (tests/blender/test_gpu_backends.py)
set -euo pipefail
PKGS="blender python3-numpy libosmesa6 chromium xvfb xdotool slurm-wlm munge parallel bubblewrap mesa-vulkan-drivers"
command -v dpkg-query >/dev/null || { echo "note: not a Debian system; install the equivalents of: $PKGS" >&2; exit 0; }
missing=""
for p in $PKGS; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
[ -z "$missing" ] && exit 0
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "installing system packages:$missing"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q
    apt-get install -y -q $missing
else
    echo "warning: missing system packages:$missing; run: sudo apt-get install -y$missing" >&2
fi
