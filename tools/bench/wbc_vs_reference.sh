#!/usr/bin/env bash
# Times the public Python reference's own WBC step (../shared/tools/refwbc/run.sh, unmodified)
# and ours (`locoman bench wbc`) on the same standing state and the same five modes, one right
# after the other on this machine, and prints our ticks with the speed-up per mode and the stage
# breakdown. Needs LOCOMAN_REF_REPO: a clone or bare mirror of github.com/linchangyi1/LocoMan
# (the harness's README says how it uses it). Extra arguments go to `locoman bench wbc`.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
harness="${REFWBC_RUN:-$root/../shared/tools/refwbc/run.sh}"
: "${LOCOMAN_REF_REPO:?set LOCOMAN_REF_REPO to a clone or bare mirror of github.com/linchangyi1/LocoMan}"
out=$(mktemp -d)
echo "reference WBC (Python, $harness) ..." >&2
"$harness" --calls "${REFWBC_CALLS:-1000}" --warmup 100 > "$out/refwbc.json"
echo "ours (locoman bench wbc) ..." >&2
(cd "$root" && cargo build --release -q -p locoman-cli)
"$root/target/release/locoman" bench wbc --reference "$out/refwbc.json" --stages "$@"
echo "reference timings: $out/refwbc.json" >&2
