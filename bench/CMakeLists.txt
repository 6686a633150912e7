# Benchmarks (Google Benchmark) and the accuracy programs behind the numbers in docs/
# (scripts/bench.sh runs them all). Programs, not timed tests.
add_executable(tfcal_bench_solve bench_solve.cpp)
target_link_libraries(tfcal_bench_solve PRIVATE tfcal_core tfcal_synthetic benchmark::benchmark)
tfcal_set_warnings(tfcal_bench_solve)

# Monte Carlo coverage of the reported σ (docs/validation.md).
add_executable(tfcal_coverage coverage.cpp)
target_link_libraries(tfcal_coverage PRIVATE tfcal_core tfcal_synthetic)
tfcal_set_warnings(tfcal_coverage)

# TOF speed (docs/performance.md) and the TOF accuracy study (docs/tof.md).
add_executable(tfcal_bench_signal bench_signal.cpp)
target_link_libraries(tfcal_bench_signal PRIVATE tfcal_core tfcal_sim benchmark::benchmark)
tfcal_set_warnings(tfcal_bench_signal)

add_executable(tfcal_tof_study tof_study.cpp)
target_link_libraries(tfcal_tof_study PRIVATE tfcal_core tfcal_sim)
tfcal_set_warnings(tfcal_tof_study)

# The simulated cell's transducer field: start-up and per-echo cost (docs/performance.md).
add_executable(tfcal_bench_acoustics bench_acoustics.cpp)
target_link_libraries(tfcal_bench_acoustics PRIVATE tfcal_sim benchmark::benchmark)
tfcal_set_warnings(tfcal_bench_acoustics)

# Fused vs TOF-only on an independent synthetic generator (docs/accuracy.md).
add_executable(tfcal_fused_study fused_study.cpp)
target_link_libraries(tfcal_fused_study PRIVATE tfcal_core)
target_include_directories(tfcal_fused_study PRIVATE ${PROJECT_SOURCE_DIR}/tests/unit/core)
tfcal_set_warnings(tfcal_fused_study)

# tfcald's overhead per calibration point (docs/performance.md).
add_executable(tfcal_bench_engine bench_engine.cpp)
target_link_libraries(tfcal_bench_engine PRIVATE tfcal_daemon tfcal_sim benchmark::benchmark)
tfcal_set_warnings(tfcal_bench_engine)

# STATUS latency under load beside a run (docs/performance.md). A plain program.
add_executable(tfcal_status_load status_load.cpp)
target_link_libraries(tfcal_status_load PRIVATE Threads::Threads)
tfcal_set_warnings(tfcal_status_load)

# Planning study of the fused routine: moves, run time on a real arm, CRLB (docs/fused-acquisition.md).
add_executable(tfcal_fused_plan_study fused_plan_study.cpp)
target_link_libraries(tfcal_fused_plan_study PRIVATE tfcal_core)
tfcal_set_warnings(tfcal_fused_plan_study)

# The accuracy study on the simulated cell: in-process cell + tfcald Engine, ≥ 20 seeds, scored
# against the hidden truth (docs/accuracy.md, scripts/bench.sh cell).
add_executable(tfcal_cell_study cell_study.cpp)
target_link_libraries(tfcal_cell_study PRIVATE tfcal_daemon tfcal_sim nlohmann_json::nlohmann_json)
target_compile_definitions(tfcal_cell_study PRIVATE TFCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
tfcal_set_warnings(tfcal_cell_study)
