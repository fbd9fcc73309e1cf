# firmware/io: EMIF latch reader, I/F pulse counter, FOG delay line (docs/firmware.md).
add_library(rins_io STATIC emif_latch_reader.cpp front_end.cpp)
rins_public_include_dir(rins_io ${PROJECT_SOURCE_DIR}/firmware)
target_link_libraries(rins_io PUBLIC rins_fw_common rins_hal)
rins_firmware_target(rins_io)
