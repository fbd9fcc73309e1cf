# hal/replay: the replay board (recorded frames through a RAM FIFO, data-paced 200 Hz interrupt,
# motion-controller responder, RAM flash): the board app::Firmware runs on in the Cortex-M7 timing
# image (targets/m7) and in its host reference (tests/target). Platform-neutral firmware code.
add_library(rins_hal_replay STATIC replay_board.cpp motion_responder.cpp)
target_include_directories(rins_hal_replay PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rins_hal_replay PUBLIC rins_hal rins_fw_common)
rins_firmware_target(rins_hal_replay)
