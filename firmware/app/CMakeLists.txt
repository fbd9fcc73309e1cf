# firmware/app: the 200 Hz loop, mode machine, rotation-path scheduler, compensation, parameter
# store (docs/firmware.md). Firmware rules apply.
add_library(rins_app STATIC compensation.cpp param_store.cpp rotation_scheduler.cpp cycle_processor.cpp firmware.cpp
            self_calibration.cpp flash_log.cpp boot_slots.cpp key_store.cpp link_service.cpp)
rins_public_include_dir(rins_app ${PROJECT_SOURCE_DIR}/firmware)
# rins_calib: app::Compensation delegates to calib::SensorCompensation (one implementation of the
# compensation formulas, the one the calibration filter runs with).
# rins_link: the board link the firmware serves (link_service.h).
target_link_libraries(rins_app PUBLIC rins_io rins_nav rins_calib rins_hal rins_link rins_fw_common)
rins_firmware_target(rins_app)
# A board of a development build accepts the public development link key (link_service.cpp).
target_compile_definitions(rins_app PRIVATE RINS_DEVELOPMENT_BOARD=$<BOOL:${RINS_DEVELOPMENT_BOARD}>)
