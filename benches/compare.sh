#!/usr/bin/env bash
# Runs `liquidsim bench` of two binaries alternately (OLD, NEW, OLD, NEW, ...) so that both see the
# same machine, and prints each run's headline lines: the figures docs/performance.md records.
#
#   benches/compare.sh OLD_BINARY NEW_BINARY [ROUNDS]
#
# e.g. OLD = a release build of an earlier commit (git worktree add /tmp/old COMMIT; cargo build
# --release there), NEW = target/release/liquidsim. Run from the repository root (the benches
# read scenes/). Nothing is written outside the benchmarks' own temporary folders.
set -euo pipefail
old=${1:?usage: benches/compare.sh OLD_BINARY NEW_BINARY [ROUNDS]}
new=${2:?usage: benches/compare.sh OLD_BINARY NEW_BINARY [ROUNDS]}
rounds=${3:-2}
for b in "$old" "$new"; do
  [ -x "$b" ] || { echo "compare.sh: $b is not an executable" >&2; exit 2; }
done
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-$(mktemp -d)}
figures() {
  local bin=$1
  "$bin" bench --backend cpu --runs 3 2>/dev/null | grep -E "Kinect|ideal|Mrays|RGB frame" || true
  "$bin" bench --dataset scenes/sweeps/paper_fill_dataset_one.toml --samples 12 --backend cpu 2>/dev/null | head -n 1
  "$bin" bench --sequence scenes/slosh_bench_qvga.toml --frames 500 --backend cpu 2>/dev/null | grep -E "^  cpu (block|ideal)"
  "$bin" bench --dataset scenes/sweeps/paper_viscosity_train.toml --samples 1 --backend cpu 2>/dev/null | head -n 1
}
for r in $(seq 1 "$rounds"); do
  for b in "$old" "$new"; do
    echo "== round $r: $b"
    figures "$b"
  done
done
