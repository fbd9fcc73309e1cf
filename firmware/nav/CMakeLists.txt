# rins_nav: WGS-84 earth model, attitude algebra, strapdown mechanization (coning/sculling),
# coarse and fine alignment. Firmware rules (docs/conventions.md).
add_library(rins_nav STATIC earth.cpp attitude.cpp strapdown.cpp alignment.cpp)
rins_public_include_dir(rins_nav ${PROJECT_SOURCE_DIR}/firmware)
target_link_libraries(rins_nav PUBLIC rins_fw_common Eigen3::Eigen)
rins_firmware_target(rins_nav)
