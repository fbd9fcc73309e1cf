# rins_link: the board link protocol (docs/protocol.md), shared by the firmware (LinkServer) and the
# host tools (framing, messages, authentication). Firmware rules: C++14, no heap.
add_library(rins_link STATIC frame.cpp messages.cpp sha256.cpp auth.cpp server.cpp isotp.cpp dev_key.cpp)
rins_public_include_dir(rins_link ${PROJECT_SOURCE_DIR}/firmware)
target_link_libraries(rins_link PUBLIC rins_fw_common)
rins_firmware_target(rins_link)
