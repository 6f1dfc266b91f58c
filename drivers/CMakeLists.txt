# drivers/: everything that touches the OS. Host-side; may allocate at open time.
find_package(PkgConfig REQUIRED)
find_package(liblzf CONFIG QUIET)
find_path(LZF_INCLUDE_DIR lzf.h PATH_SUFFIXES liblzf REQUIRED)
find_library(LZF_LIBRARY lzf REQUIRED)

add_library(seamstream_cloudio STATIC src/cloud_io.cpp src/calib_io.cpp src/frame_profiler.cpp src/pgm_io.cpp)
target_include_directories(seamstream_cloudio PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include PRIVATE ${LZF_INCLUDE_DIR})
target_link_libraries(seamstream_cloudio PUBLIC seamstream_core PRIVATE ${LZF_LIBRARY})
target_compile_options(seamstream_cloudio PRIVATE ${SEAMSTREAM_HOST_WARNINGS})

find_path(PCAP_INCLUDE_DIR pcap/pcap.h REQUIRED)
find_library(PCAP_LIBRARY pcap REQUIRED)
add_library(seamstream_net STATIC src/udp.cpp src/pcap_io.cpp src/usbmon_io.cpp src/frame_sink.cpp src/socketcan.cpp src/can_link.cpp src/v4l2_capture.cpp)
target_include_directories(seamstream_net PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include PRIVATE ${PCAP_INCLUDE_DIR})
target_link_libraries(seamstream_net PUBLIC seamstream_core PRIVATE ${PCAP_LIBRARY})
target_compile_options(seamstream_net PRIVATE ${SEAMSTREAM_HOST_WARNINGS})

pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
add_library(seamstream_auth STATIC src/auth.cpp)
target_include_directories(seamstream_auth PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(seamstream_auth PUBLIC seamstream_core PRIVATE PkgConfig::SODIUM)
target_compile_options(seamstream_auth PRIVATE ${SEAMSTREAM_HOST_WARNINGS})

# USB profilers (libusb-1.0): drivers/usb_source.hpp, docs/usb_protocol.md.
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
add_library(seamstream_usb STATIC src/usb_source.cpp)
target_include_directories(seamstream_usb PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(seamstream_usb PUBLIC seamstream_core PRIVATE PkgConfig::LIBUSB)
target_compile_options(seamstream_usb PRIVATE ${SEAMSTREAM_HOST_WARNINGS})
