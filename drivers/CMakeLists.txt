# drivers/: everything that touches the OS, one folder a driver, each its own static library
# (seamstream_drv_<folder>) with its headers under <folder>/include/seamstream/drivers/. Host-side;
# they may allocate at open time, never per scanline.
#   udp/     UDP sockets (SSPF in, SSRF out) and the receive thread's scanline ring
#   pcap/    capture files: pcap(ng) of SSPF / VLP-16 datagrams, usbmon captures of the USB protocol
#   v4l2/    V4L2 cameras (camera + line-laser profilers)
#   usb/     USB profilers over libusb-1.0 (docs/usb_protocol.md)
#   can/     SocketCAN, ISO-TP and CAN FD to the robot
#   cloud/   cloud files: PLY, PCD (incl. binary_compressed), XYZ
#   frames/  camera frame files (PGM)
#   calib/   camera calibration files (OpenCV YAML)
#   auth/    the robot link's keys (libsodium)
#   camera/  frames to profiles: lib's optics/frame_profiler from a calibration file, in memory of its own
#   sink/    the robot link's frame queue, budget and transport interface: lib's pipeline/frame_queue, owned
#   genicam/ GigE Vision and USB3 Vision cameras and 3-D profilers (Aravis)
find_package(PkgConfig REQUIRED)
find_package(liblzf CONFIG QUIET)
find_path(LZF_INCLUDE_DIR lzf.h PATH_SUFFIXES liblzf REQUIRED)
find_library(LZF_LIBRARY lzf REQUIRED)
find_path(PCAP_INCLUDE_DIR pcap/pcap.h REQUIRED)
find_library(PCAP_LIBRARY pcap REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)

# seamstream_driver(FOLDER SOURCES... [DEPS targets...]): one driver's library.
function(seamstream_driver folder)
  cmake_parse_arguments(D "" "" "SOURCES;DEPS" ${ARGN})
  set(t seamstream_drv_${folder})
  add_library(${t} STATIC ${D_SOURCES})
  target_include_directories(${t} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/include)
  target_link_libraries(${t} PUBLIC seamstream_core ${D_DEPS})
  target_compile_options(${t} PRIVATE ${SEAMSTREAM_HOST_WARNINGS})
endfunction()

seamstream_driver(calib SOURCES calib/calib_io.cpp)
seamstream_driver(cloud SOURCES cloud/cloud_io.cpp)
target_include_directories(seamstream_drv_cloud PRIVATE ${LZF_INCLUDE_DIR})
target_link_libraries(seamstream_drv_cloud PRIVATE ${LZF_LIBRARY})
seamstream_driver(frames SOURCES frames/pgm_io.cpp)
seamstream_driver(camera SOURCES camera/frame_profiler.cpp DEPS seamstream_drv_calib)
seamstream_driver(udp SOURCES udp/udp.cpp)
seamstream_driver(pcap SOURCES pcap/pcap_io.cpp pcap/usbmon_io.cpp)
target_include_directories(seamstream_drv_pcap PRIVATE ${PCAP_INCLUDE_DIR})
target_link_libraries(seamstream_drv_pcap PRIVATE ${PCAP_LIBRARY})
# sink/: lib's frame queue (pipeline/frame_queue.hpp) in memory of its own, header-only.
add_library(seamstream_drv_sink INTERFACE)
target_include_directories(seamstream_drv_sink INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/sink/include)
target_link_libraries(seamstream_drv_sink INTERFACE seamstream_core)
seamstream_driver(can SOURCES can/socketcan.cpp can/can_link.cpp DEPS seamstream_drv_sink)
seamstream_driver(v4l2 SOURCES v4l2/v4l2_capture.cpp)
seamstream_driver(auth SOURCES auth/auth.cpp)
target_link_libraries(seamstream_drv_auth PRIVATE PkgConfig::SODIUM)
seamstream_driver(usb SOURCES usb/usb_source.cpp)
target_link_libraries(seamstream_drv_usb PRIVATE PkgConfig::LIBUSB)

# The groups the CLI, the tests and the benchmarks link.
add_library(seamstream_cloudio INTERFACE)
target_link_libraries(seamstream_cloudio INTERFACE seamstream_drv_cloud seamstream_drv_calib seamstream_drv_frames
                      seamstream_drv_camera)
add_library(seamstream_net INTERFACE)
target_link_libraries(seamstream_net INTERFACE seamstream_drv_udp seamstream_drv_pcap seamstream_drv_sink
                      seamstream_drv_can seamstream_drv_v4l2)
add_library(seamstream_auth INTERFACE)
target_link_libraries(seamstream_auth INTERFACE seamstream_drv_auth)
add_library(seamstream_usb INTERFACE)
target_link_libraries(seamstream_usb INTERFACE seamstream_drv_usb)
# genicam/: GigE Vision and USB3 Vision cameras and 3-D profilers through Aravis 0.8 (docs/genicam.md).
pkg_check_modules(ARAVIS REQUIRED IMPORTED_TARGET aravis-0.8)
seamstream_driver(genicam SOURCES genicam/genicam_source.cpp genicam/genicam_lines.cpp)
target_link_libraries(seamstream_drv_genicam PRIVATE PkgConfig::ARAVIS)
target_link_libraries(seamstream_net INTERFACE seamstream_drv_genicam)

# robot/: the robot controller's own real-time interfaces (KUKA RSI over pugixml, ABB EGM over
# libprotobuf with drivers/robot/egm.proto), answering with lib/'s correction stage.
find_package(pugixml REQUIRED)
find_package(Protobuf REQUIRED)
# Seen by every directory that links seamstream_drv_robot (its static library carries them as link-only).
foreach(t pugixml protobuf::libprotobuf-lite protobuf::libprotobuf)
  if(TARGET ${t})
    get_target_property(imported_global ${t} IMPORTED_GLOBAL)
    if(NOT imported_global)
      set_target_properties(${t} PROPERTIES IMPORTED_GLOBAL TRUE)
    endif()
  endif()
endforeach()
protobuf_generate_cpp(SEAMSTREAM_EGM_SRCS SEAMSTREAM_EGM_HDRS robot/egm.proto)
seamstream_driver(robot SOURCES robot/robot_spec.cpp robot/rsi_codec.cpp robot/egm_codec.cpp robot/robot_server.cpp
                  ${SEAMSTREAM_EGM_SRCS})
target_include_directories(seamstream_drv_robot PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(seamstream_drv_robot PRIVATE pugixml protobuf::libprotobuf-lite Threads::Threads)
# The generated code is not held to the project's warnings.
set_source_files_properties(${SEAMSTREAM_EGM_SRCS} PROPERTIES COMPILE_OPTIONS "-w")
