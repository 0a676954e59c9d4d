#!/usr/bin/env bash
# Builds tools/oracle/bench_pinocchio.cpp against the Pinocchio that `pip install pin` ships
# (headers and shared libraries under cmeel.prefix) and Debian's Eigen, then prints the JSON
# report for the LocoMan URDF. Compare with:
#   tools/oracle/bench_pinocchio.sh > /tmp/pin.json
#   cargo run --release -p locoman-cli -- bench dynamics --baseline /tmp/pin.json
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
python3 -c "import pinocchio" 2>/dev/null || python3 -m pip install --quiet pin >&2
[ -d /usr/include/eigen3 ] || { apt-get update -qq >&2 && apt-get install -y -qq libeigen3-dev >&2; }
prefix="$(python3 -c 'import cmeel, os; print(os.path.join(os.path.dirname(cmeel.__file__), "..", "cmeel.prefix"))' 2>/dev/null \
  || python3 -c 'import sysconfig, os; print(os.path.join(sysconfig.get_paths()["purelib"], "cmeel.prefix"))')"
prefix="$(cd "$prefix" && pwd)"
out="$root/target/pinocchio-bench/bench"
mkdir -p "$(dirname "$out")"
if [ ! -x "$out" ] || [ "$root/tools/oracle/bench_pinocchio.cpp" -nt "$out" ]; then
g++ -std=c++17 -O3 -DNDEBUG ${CXXFLAGS_EXTRA:-} -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12 -o "$out" "$root/tools/oracle/bench_pinocchio.cpp" \
  -I"$prefix/include" -I/usr/include/eigen3 -L"$prefix/lib" -Wl,-rpath,"$prefix/lib" \
  -lpinocchio_default -lboost_serialization >&2
fi
python3 - "$root/assets/urdf/locoman.urdf" "$out.model.bin" <<'PY'
import sys
import pinocchio as pin
model = pin.buildModelFromUrdf(sys.argv[1], pin.JointModelFreeFlyer())
model.name = "locoman"
model.saveToBinary(sys.argv[2])
PY
"$out" "$out.model.bin" "${1:-20000}" "${2:-1_FR_eef}" "${3:-5}"
