#!/bin/sh
# Runs one GUI test in a real Blender window on a virtual X server:
#   run_gui_test.sh LAUNCHER TEST_SCRIPT NAME
# Blender gets fresh, empty user config and scripts folders (never the user's own), and a
# 1280x960 window filling the screen. The exit code is the test's (see gui_harness.py); a
# missing or failing Xvfb fails the test, with Xvfb's own messages.
set -eu
if [ $# -ne 3 ]; then
  echo "usage: $0 LAUNCHER TEST_SCRIPT NAME" >&2
  exit 64
fi
launcher=$1
script=$2
name=$3
for tool in xvfb-run Xvfb xauth xdotool; do
  if ! command -v "$tool" >/dev/null 2>&1; then
    echo "$tool is not installed: the GUI tests need xvfb, xauth and xdotool" \
      "(tools/install-deps installs them)" >&2
    exit 1
  fi
done
tmp=$(mktemp -d "${TMPDIR:-/tmp}/relativistic-gui.XXXXXX")
trap 'rm -rf "$tmp"' EXIT INT TERM
mkdir -p "$tmp/config" "$tmp/scripts"
status=0
BLENDER_USER_CONFIG="$tmp/config" BLENDER_USER_SCRIPTS="$tmp/scripts" \
  xvfb-run -a -e "$tmp/xvfb.log" -s "-screen 0 1280x960x24 -nolisten tcp" \
  "$launcher" --factory-startup -p 0 0 1280 960 --python-exit-code 1 \
  --python "$script" -- "$name" || status=$?
if [ "$status" -ne 0 ] && [ -s "$tmp/xvfb.log" ]; then
  echo "--- Xvfb's messages:" >&2
  cat "$tmp/xvfb.log" >&2
fi
exit "$status"
