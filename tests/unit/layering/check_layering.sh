#!/bin/sh
# The layers include only downwards: drivers/ knows nothing of the daemon or the tools, and the
# daemon nothing of the tools (the driver table in drivers/registry is what both read).
# Usage: check_layering.sh SOURCE_DIR
src=${1:?source dir}
status=0
check() {  # check DIR PATTERN WHY
  hits=$(grep -rnE "^[[:space:]]*#[[:space:]]*include[[:space:]]+\"($2)/" "$src/$1" --include='*.h' --include='*.cpp' 2>/dev/null)
  if [ -n "$hits" ]; then
    echo "$1/ must not include $2/ ($3):"
    echo "$hits"
    status=1
  fi
}
check daemon tools "the service does not depend on the offline tool"
check drivers "daemon|tools" "drivers know their wire protocol only"
check calib "drivers|daemon|tools" "the library does math only"
exit $status
