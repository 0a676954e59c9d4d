#!/usr/bin/env bash
# Runs check_dynamics_cli.py on every URDF under the given folders (default: the robot
# descriptions of PyPI's example-robot-data, installed on demand) and prints one line per file.
#   tools/oracle/check_many.sh [--random N] [DIR...]
set -uo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
n=100
if [ "${1:-}" = "--random" ]; then n="$2"; shift 2; fi
dirs=("$@")
if [ ${#dirs[@]} -eq 0 ]; then
  python3 -c "import pinocchio" 2>/dev/null || python3 -m pip install --quiet pin >&2
  prefix="$(python3 -c 'import sysconfig, os; print(os.path.join(sysconfig.get_paths()["purelib"], "cmeel.prefix"))')"
  [ -d "$prefix/share/example-robot-data" ] || python3 -m pip install --quiet example-robot-data >&2
  dirs=("$prefix/share/example-robot-data/robots")
fi
(cd "$root" && cargo build --quiet --release -p locoman-cli)
find "${dirs[@]}" -name '*.urdf' | sort | while read -r urdf; do
  out="$(python3 "$root/tools/oracle/check_dynamics_cli.py" "$urdf" --random "$n" 2>&1)"
  if [ $? -eq 0 ]; then
    echo "ok    $(basename "$urdf"): ${out##*: }"
  else
    reason="$(RUST_BACKTRACE=0 "$root/target/release/locoman" dynamics --urdf "$urdf" --random 1 2>&1 >/dev/null | grep -v WARN | tail -1 | sed 's/^ *//')"
    [ -z "$reason" ] && reason="$(echo "$out" | tail -1)"
    echo "FAIL  $(basename "$urdf"): $reason"
  fi
done
