# rins_calib: the 43-state online self-calibration filter and the sensor compensation
# (docs/calibration-model.md). Firmware rules apply.
add_library(rins_calib STATIC states.cpp compensation.cpp error_model.cpp filter.cpp reference_attitude.cpp residual_check.cpp)
rins_public_include_dir(rins_calib ${PROJECT_SOURCE_DIR}/firmware)
target_link_libraries(rins_calib PUBLIC rins_nav rins_fw_common Eigen3::Eigen)
rins_firmware_target(rins_calib)
