#!/usr/bin/env bash
# Runs the benchmarks and studies whose numbers are in docs/performance.md, docs/validation.md and
# docs/tof.md, docs/fused-acquisition.md and docs/accuracy.md, printing the machine and date first.
# Release build in build-release/.
# Usage: scripts/bench.sh [solve|coverage|tof|tof-study|acoustics|engine|fused|plan|cell|all]   (default: all; tof-study and cell take minutes)
# cell: the accuracy study on the simulated cell (bench/cell_study.cpp); extra arguments go to it, e.g.
#   scripts/bench.sh cell 20 abc --routine fused
set -euo pipefail
cd "$(dirname "$0")/.."
what="${1:-all}"
cmake -S . -B build-release -G Ninja -DCMAKE_BUILD_TYPE=Release -DTFCAL_BUILD_TESTS=OFF >/dev/null
cmake --build build-release -j "$(nproc)" --target tfcal_bench_solve tfcal_coverage tfcal_bench_signal tfcal_tof_study \
  tfcal_bench_acoustics tfcal_bench_engine tfcal_fused_study tfcal_fused_plan_study tfcal_cell_study
echo "date: $(date -u +%Y-%m-%dT%H:%MZ) machine: $(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p' | head -1)"
agg=(--benchmark_repetitions=3 --benchmark_report_aggregates_only=true)
case "$what" in solve|all) ./build-release/bench/tfcal_bench_solve "${agg[@]}" ;; esac
case "$what" in coverage|all) ./build-release/bench/tfcal_coverage 500 ;; esac
case "$what" in tof|all) ./build-release/bench/tfcal_bench_signal "${agg[@]}" ;; esac
case "$what" in tof-study|all) ./build-release/bench/tfcal_tof_study 1000 1 pbas ;; esac
case "$what" in acoustics|all) ./build-release/bench/tfcal_bench_acoustics "${agg[@]}" ;; esac
case "$what" in engine|all) ./build-release/bench/tfcal_bench_engine "${agg[@]}" ;; esac
case "$what" in fused|all) ./build-release/bench/tfcal_fused_study 1000 ;; esac
case "$what" in plan|all) ./build-release/bench/tfcal_fused_plan_study 300 ;; esac
case "$what" in cell|all) shift || true; ./build-release/bench/tfcal_cell_study "${@:-20}" ;; esac
