# rins_host: link transports (TCP, USB via libusb, CAN via SocketCAN + ISO-TP), the protocol client,
# JSON forms and the calibration report; rins: the CLI (build/bin/rins).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)

# rins_link_capture: the link capture format and the telemetry CSV (rins record, rins-emu export).
add_library(rins_link_capture STATIC link_capture.cpp)
target_include_directories(rins_link_capture PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rins_link_capture PUBLIC rins_link)
rins_project_warnings(rins_link_capture)

add_library(rins_host STATIC tcp_transport.cpp usb_transport.cpp can_transport.cpp open_transport.cpp
            client.cpp calib_json.cpp report.cpp)
target_include_directories(rins_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rins_host PUBLIC rins_link rins_link_capture nlohmann_json::nlohmann_json PkgConfig::LIBUSB)
rins_project_warnings(rins_host)

add_executable(rins main.cpp)
target_link_libraries(rins PRIVATE rins_host CLI11::CLI11)
rins_project_warnings(rins)
target_compile_definitions(rins PRIVATE RINS_VERSION="${PROJECT_VERSION}")
