#!/usr/bin/env bash
# Loads a fluidbed report.html in headless Chromium and writes a screenshot of it.
#   bash scripts/report-screenshot.sh runs/demo/report.html docs/report_screenshot.png [W H]
# Fails (exit 1) when the page references a file that does not exist, when Chromium reports a
# load error, or when no screenshot comes out. Installs Debian's `chromium` when missing (root).
set -euo pipefail
page=${1:?usage: report-screenshot.sh REPORT.html OUT.png [WIDTH HEIGHT]}
out=${2:?usage: report-screenshot.sh REPORT.html OUT.png [WIDTH HEIGHT]}
width=${3:-1200}
height=${4:-2400}
[ -f "$page" ] || { echo "error: $page: no such file" >&2; exit 1; }
if ! command -v chromium >/dev/null; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update -qq && apt-get install -y -qq chromium >/dev/null
  else
    echo "error: chromium is not installed (as root: apt-get install -y chromium)" >&2; exit 1
  fi
fi
dir=$(cd "$(dirname "$page")" && pwd)
abs="$dir/$(basename "$page")"
# 1. Every src/href of the page exists beside it.
missing=0
while IFS= read -r ref; do
  case "$ref" in http:*|https:*|data:*|\#*|"") continue ;; esac
  if [ ! -e "$dir/$ref" ]; then echo "error: $page references $ref, which does not exist" >&2; missing=1; fi
done < <(grep -oE '(src|href)="[^"]*"' "$abs" | sed -E 's/^(src|href)="//; s/"$//')
[ "$missing" = 0 ] || exit 1
# 2. Chromium loads it: the DOM has the title and every image, and no load error is logged.
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
flags=(--headless --no-sandbox --disable-gpu --hide-scrollbars --user-data-dir="$profile"
       --enable-logging=stderr --v=0)
dom=$(chromium "${flags[@]}" --dump-dom "file://$abs" 2>"$profile/dom.log")
grep -q "<h1>" <<<"$dom" || { echo "error: Chromium shows no <h1> for $page" >&2; exit 1; }
n_img=$(grep -o "<img " <<<"$dom" | wc -l)
# 3. The screenshot.
mkdir -p "$(dirname "$out")"
out_abs="$(cd "$(dirname "$out")" && pwd)/$(basename "$out")"
chromium "${flags[@]}" --window-size="$width,$height" --screenshot="$out_abs" "file://$abs" \
  2>"$profile/shot.log"
if grep -hE "ERR_FILE_NOT_FOUND|Failed to load|net::ERR_" "$profile/dom.log" "$profile/shot.log" >&2; then
  echo "error: Chromium reported a load error for $page" >&2; exit 1
fi
[ -s "$out_abs" ] || { echo "error: no screenshot written" >&2; exit 1; }
echo "$page: loaded in $(chromium --version | head -1), $n_img images; screenshot $out (${width}×${height})"
