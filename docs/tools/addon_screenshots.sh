#!/usr/bin/env bash
# The screenshots of docs/addon.md: Debian's Blender 3.4 in a real window (Xvfb, 1920 x 1400, UI scale 1, the
# default layout) with the add-on installed by 'saucepan blender install' into a throw-away BLENDER_USER_SCRIPTS. It
# builds a honey-mayonnaise scene, shoots the Saucepan panel, bakes with the viewport preview showing, and shoots
# the preset picker. Writes docs/images/addon_*.png. Needs Xvfb (apt-get install xvfb) and ./run setup's .venv.
#   docs/tools/addon_screenshots.sh [--blender PATH]
set -euo pipefail
cd "$(dirname "$0")/../.."
BLENDER=${BLENDER:-blender}
[ "${1:-}" = --blender ] && BLENDER=$2
command -v Xvfb >/dev/null || { echo "addon_screenshots.sh: needs Xvfb (apt-get install xvfb)" >&2; exit 2; }
command -v "$BLENDER" >/dev/null || { echo "addon_screenshots.sh: no Blender at '$BLENDER' (--blender PATH)" >&2; exit 2; }
work=$(mktemp -d)
display=:$((100 + $$ % 100))
Xvfb "$display" -screen 0 1920x1400x24 -nolisten tcp >"$work/xvfb.log" 2>&1 &
xvfb=$!
trap 'kill "$xvfb" 2>/dev/null || true; rm -rf "$work"' EXIT
sleep 2
export BLENDER_USER_SCRIPTS="$work/scripts" BLENDER_USER_CONFIG="$work/config"
.venv/bin/saucepan blender install --blender "$BLENDER"
# open a saved file, not the factory start: Blender then shows no splash screen over the window
"$BLENDER" -b --factory-startup --python-expr "import bpy; bpy.ops.wm.save_as_mainfile(filepath='$work/start.blend')" \
  >/dev/null
DISPLAY="$display" "$BLENDER" "$work/start.blend" --python docs/tools/addon_screenshots.py -- "$work" \
  >"$work/blender.log" 2>&1 || { tail -20 "$work/blender.log" >&2; exit 1; }
grep "^SHOT" "$work/blender.log" || { tail -20 "$work/blender.log" >&2; exit 1; }
.venv/bin/python docs/tools/addon_screenshots.py --crop "$work" "${SHOTS_OUT:-docs/images}"
[ -z "${SHOTS_KEEP:-}" ] || cp "$work"/*.png "$SHOTS_KEEP"
