#!/bin/sh
# Copies the user guide's pictures from the screenshots the GUI tests took (ctest -L gui) into
# docs/images/guide/, scaled to 640 pixels wide. Usage: sh tools/guide_images.sh [BUILD]
# The effects' pictures want more viewport samples than the test needs: run the GUI tests as
# `REL_GUIDE_SAMPLES=24 ctest -L gui` first.
set -eu
cd "$(dirname "$0")/.."
shots=${1:-build}/tests/gui-shots
out=docs/images/guide
mkdir -p "$out"
for name in render_tab object_tab_motion material_tab world_tab light_tab camera_tab \
            viewport_in_camera_view_matches_f12 f12_shows_partial_images-partial \
            f12_shows_partial_images-final guide-classical guide-light_delay guide-doppler \
            guide-searchlight; do
  if [ ! -f "$shots/$name.png" ]; then
    echo "missing $shots/$name.png: run REL_GUIDE_SAMPLES=24 ctest -L gui in the build first" >&2
    exit 1
  fi
  ffmpeg -y -loglevel error -i "$shots/$name.png" -vf "scale='min(640,iw)':-2" "$out/$name.png"
done
echo "guide images in $out"
