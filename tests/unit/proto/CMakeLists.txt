# The wire and file contracts: record CSV, register map, SCPI codec, pulser table and its TOML form.
tfcal_add_test(tfcal_proto_tests LABEL unit
  SOURCES test_records.cpp test_record_kinds.cpp test_solve_json.cpp test_modbus_map.cpp test_scpi.cpp test_pulser_table.cpp
          test_pulser_table_toml.cpp
  LIBS tfcal_proto tfcal_proto_toml)
