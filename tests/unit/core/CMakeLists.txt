# The maths: poses, kinematics, plane, solvers, sound speed, TOF. Synthetic records and rendered
# echoes (sim) serve as independent inputs.
tfcal_add_test(tfcal_core_tests LABEL unit
  SOURCES test_pose.cpp test_kinematics.cpp test_plane.cpp test_calibration.cpp
          test_sound_speed.cpp test_signal.cpp
  LIBS tfcal_core tfcal_synthetic tfcal_sim)

# Own binary: it replaces the global operator new to count allocations on the TOF hot path.
tfcal_add_test(tfcal_signal_alloc_tests LABEL unit SOURCES test_signal_alloc.cpp
  LIBS tfcal_core tfcal_sim)

# Peak-up, edge-crossing and fused-estimator tests (issue 10, core only), on an independent
# synthetic generator (fused_synth.hpp).
tfcal_add_test(tfcal_fused_tests LABEL unit
  SOURCES test_fused_peakup.cpp test_fused_edge.cpp test_fused.cpp test_fused_records.cpp
  LIBS tfcal_core)

# Run planning and the calibration-problem file (tfcald's run, pure parts).
tfcal_add_test(tfcal_planning_tests LABEL unit SOURCES test_planning.cpp test_problem.cpp
          test_fused_plan.cpp
  LIBS tfcal_core)
