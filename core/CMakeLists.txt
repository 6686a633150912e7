# tfcal_core: pure math and signal processing — no I/O, clocks, threads or logging.
add_library(tfcal_core STATIC
  src/errors.cpp
  src/pose.cpp
  src/kinematics.cpp
  src/plane.cpp
  src/sound_speed.cpp
  src/calibration.cpp
  src/records.cpp
  src/validate.cpp   # physical-input validation shared by every front end
  src/planning.cpp   # acquisition and verification pose planning
  src/fused_plan.cpp # peak-up grids, edge scans and the run-time model of the fused routine
  src/problem.cpp    # the calibration-problem file ↔ CalibrationProblem
  # A-scan signal processing: pulse model and bounds, FFT, TOF estimators
  src/signal/pulse.cpp
  src/signal/fft.cpp
  src/signal/tof.cpp
  # fused calibration: peak-up and edge-crossing fits, the joint estimator (issue 10, core only)
  src/peakup.cpp
  src/edge.cpp
  src/fused.cpp
  src/fused_records.cpp)  # peak-up and edge groups of raw samples → fused records
target_include_directories(tfcal_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tfcal_core PUBLIC tfcal_proto Eigen3::Eigen PRIVATE NLopt::nlopt
  PkgConfig::FFTW3)
tfcal_set_warnings(tfcal_core)
