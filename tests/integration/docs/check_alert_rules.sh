#!/bin/sh
# Extracts the ```yaml block of docs/telemetry.md and checks it with promtool (skips, 77, without).
set -eu
doc=$1
if ! command -v promtool >/dev/null 2>&1; then
  echo "promtool not installed: skipping"
  exit 77
fi
rules=$(mktemp --suffix=.yml)
trap 'rm -f "$rules"' EXIT
awk '/^```yaml$/ {on=1; next} /^```$/ {on=0} on' "$doc" > "$rules"
test -s "$rules" || { echo "no yaml block in $doc"; exit 1; }
promtool check rules "$rules"
