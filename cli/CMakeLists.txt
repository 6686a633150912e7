add_library(tfcal_cli_lib STATIC
  args.cpp
  client.cpp
  commands.cpp
  result_view.cpp)  # the human view of a combined (fused + TOF-only) result
target_include_directories(tfcal_cli_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tfcal_cli_lib PUBLIC tfcal_core tfcal_synthetic nlohmann_json::nlohmann_json CLI11::CLI11
  Boost::headers Threads::Threads)
tfcal_set_warnings(tfcal_cli_lib)

add_executable(tfcal main.cpp)
target_link_libraries(tfcal PRIVATE tfcal_cli_lib)
tfcal_set_warnings(tfcal)
install(TARGETS tfcal RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
target_compile_definitions(tfcal_cli_lib PRIVATE TFCAL_VERSION="${PROJECT_VERSION}")
