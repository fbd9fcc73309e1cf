# firmware/io: EMIF latch reader, I/F pulse counter, FOG delay line (docs/firmware.md).
add_library(rins_io STATIC emif_latch_reader.cpp front_end.cpp)
target_include_directories(rins_io PUBLIC ${PROJECT_SOURCE_DIR}/firmware)
target_link_libraries(rins_io PUBLIC rins_fw_common rins_hal)
rins_firmware_target(rins_io)
