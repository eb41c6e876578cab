#!/bin/sh
# Installs the project into a staging directory (cmake --install with DESTDIR), then checks the
# installed unit files with systemd-analyze verify. verify insists that ExecStart= is executable,
# so the staged copy of the unit points at the staged ptzcald. Skips (exit 77) without systemd-analyze.
set -eu
build_dir=$1
if ! command -v systemd-analyze >/dev/null 2>&1; then
  echo "systemd-analyze not installed: skipping"
  exit 77
fi
stage=$(mktemp -d)
trap 'rm -rf "$stage"' EXIT
DESTDIR="$stage" cmake --install "$build_dir" >/dev/null
prefix=$(sed -n 's/^CMAKE_INSTALL_PREFIX:PATH=//p' "$build_dir/CMakeCache.txt")
unit_dir=$(find "$stage" -type d -path '*/systemd/system' | head -n1)
test -n "$unit_dir" || { echo "no unit directory installed"; exit 1; }
for f in ptzcald.service ptzcald.socket; do
  test -f "$unit_dir/$f" || { echo "missing $f"; exit 1; }
done
for f in sysusers.d/ptzcal.conf tmpfiles.d/ptzcal.conf; do
  find "$stage" -path "*/$f" | grep -q . || { echo "missing $f"; exit 1; }
done
sbin=$(grep '^ExecStart=' "$unit_dir/ptzcald.service" | sed 's/^ExecStart=\([^ ]*\).*/\1/')
test -x "$stage$sbin" || { echo "ExecStart binary $sbin not installed"; exit 1; }
mkdir "$stage/check"
sed "s|^ExecStart=$sbin|ExecStart=$stage$sbin|" "$unit_dir/ptzcald.service" > "$stage/check/ptzcald.service"
cp "$unit_dir/ptzcald.socket" "$stage/check/ptzcald.socket"
systemd-analyze verify "$stage/check/ptzcald.service" "$stage/check/ptzcald.socket"
echo "units verified (prefix $prefix)"
