#!/bin/bash
# Loads bash-completion and our scripts, completes a few command lines as bash would, and checks
# the candidates. Skips (77) without bash-completion.
set -u
dir=$1
bc=/usr/share/bash-completion/bash_completion
if [ ! -r "$bc" ]; then
  echo "bash-completion not installed: skipping"
  exit 77
fi
# shellcheck disable=SC1090
source "$bc"
source "$dir/ptzctl.bash"
source "$dir/ptzcal.bash"

failures=0
# complete_line "LINE" FUNCTION: the candidates for the last word of LINE, one per line.
complete_line() {
  local line=$1 fn=$2
  read -r -a COMP_WORDS <<<"$line"
  if [[ $line == *" " ]]; then COMP_WORDS+=(""); fi
  COMP_CWORD=$((${#COMP_WORDS[@]} - 1))
  COMP_LINE=$line
  COMP_POINT=${#line}
  COMPREPLY=()
  "$fn" "${COMP_WORDS[0]}" "${COMP_WORDS[COMP_CWORD]}" "${COMP_WORDS[COMP_CWORD-1]:-}"
  printf '%s\n' "${COMPREPLY[@]}"
}
expect() {
  local line=$1 fn=$2 want=$3
  if ! complete_line "$line" "$fn" | grep -qx -- "$want"; then
    echo "FAIL: '$line' does not offer '$want' (got: $(complete_line "$line" "$fn" | tr '\n' ' '))"
    failures=$((failures + 1))
  fi
}
refuse() {
  local line=$1 fn=$2 unwanted=$3
  if complete_line "$line" "$fn" | grep -qx -- "$unwanted"; then
    echo "FAIL: '$line' offers '$unwanted'"
    failures=$((failures + 1))
  fi
}

expect "ptzctl rec" _ptzctl recalibrate
expect "ptzctl met" _ptzctl metrics
refuse "ptzctl rec" _ptzctl status
expect "ptzctl --ver" _ptzctl --version
expect "ptzctl --json exp" _ptzctl export
expect "ptzctl export --format " _ptzctl opencv-yaml
expect "ptzctl move --" _ptzctl --pan
expect "ptzctl subscribe dr" _ptzctl drift
expect "ptzctl log-level de" _ptzctl debug
expect "ptzcal sel" _ptzcal selfcal
expect "ptzcal --ver" _ptzcal --version
expect "ptzcal selfcal --met" _ptzcal --method
expect "ptzcal sim-" _ptzcal sim-ip
expect "ptzcal sim-ip --rtsp" _ptzcal --rtsp-port
expect "ptzcal sim-ip --encoding " _ptzcal h264
expect "ptzcal selfcal --method pan-tilt-c" _ptzcal pan-tilt-closed-form
expect "ptzcal selfcal --matches m.json --format ros" _ptzcal ros-camera-info
expect "ptzcal ptz --driver pel" _ptzcal pelco-d
expect "ptzcal ptz --driver visca move-a" _ptzcal move-abs

if [ "$failures" -ne 0 ]; then
  echo "$failures completion checks failed"
  exit 1
fi
echo "completion checks passed"
