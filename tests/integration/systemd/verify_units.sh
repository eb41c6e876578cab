#!/bin/sh
# Installs the project into a staging directory (cmake --install with DESTDIR, prefix /usr as the
# package does), then checks the installed units with systemd-analyze verify --root=STAGE: verify
# insists that ExecStart= is executable, and under --root it looks for it in the stage. Also
# checks that the unit runs the installed ptzcald with the installed configuration.
# Skips (exit 77) without systemd-analyze.
set -eu
build_dir=$1
if ! command -v systemd-analyze >/dev/null 2>&1; then
  echo "systemd-analyze not installed: skipping"
  exit 77
fi
stage=$(mktemp -d)
trap 'rm -rf "$stage"' EXIT
DESTDIR="$stage" cmake --install "$build_dir" --prefix /usr --component runtime >/dev/null
unit_dir=$(pkg-config systemd --variable=systemdsystemunitdir 2>/dev/null || echo /lib/systemd/system)
for f in ptzcald.service ptzcald.socket; do
  test -f "$stage$unit_dir/$f" || { echo "missing $unit_dir/$f"; exit 1; }
done
for f in /usr/lib/sysusers.d/ptzcal.conf /usr/lib/tmpfiles.d/ptzcal.conf /etc/ptzcal/ptzcald.toml; do
  test -f "$stage$f" || { echo "missing $f"; exit 1; }
done
exec_start=$(sed -n 's/^ExecStart=//p' "$stage$unit_dir/ptzcald.service")
case $exec_start in
  "/usr/sbin/ptzcald --config /etc/ptzcal/ptzcald.toml "*) ;;
  *) echo "ExecStart=$exec_start: not the installed ptzcald with the installed configuration"; exit 1 ;;
esac
test -x "$stage/usr/sbin/ptzcald" || { echo "ExecStart binary not installed"; exit 1; }
"$stage/usr/sbin/ptzcald" --check-config --config "$stage/etc/ptzcal/ptzcald.toml"
"$(dirname "$0")/../../../scripts/verify-units" "$stage" "$unit_dir/ptzcald.service" "$unit_dir/ptzcald.socket"
# The service with each documented drop-in in place, as docs/systemd.md installs them.
for dropin in "$stage"/usr/share/doc/ptzcal/systemd/*.conf; do
  test -f "$dropin" || { echo "no drop-ins installed"; exit 1; }
  mkdir -p "$stage/etc/systemd/system/ptzcald.service.d"
  cp "$dropin" "$stage/etc/systemd/system/ptzcald.service.d/"
  "$(dirname "$0")/../../../scripts/verify-units" "$stage" "$unit_dir/ptzcald.service"
  rm "$stage/etc/systemd/system/ptzcald.service.d/$(basename "$dropin")"
done
echo "units verified"
