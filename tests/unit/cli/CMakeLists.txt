# The `tfcal` tool in-process (cli::run): solve, plane, synth, tof.
tfcal_add_test(tfcal_cli_tests LABEL unit SOURCES test_cli.cpp test_cli_tof.cpp test_cli_fused.cpp
  LIBS tfcal_cli_lib tfcal_sim)
