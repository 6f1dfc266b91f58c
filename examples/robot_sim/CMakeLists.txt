# Robot controller simulators (KUKA RSI, ABB EGM): independent peers that play
# the robot side of the real-time sensor interfaces. Written from the public
# protocol descriptions only; see README.md.
find_package(pugixml QUIET)
find_package(Protobuf QUIET)
if(NOT pugixml_FOUND OR NOT Protobuf_FOUND OR NOT Protobuf_PROTOC_EXECUTABLE)
  message(STATUS "robot_sim: pugixml or protobuf (libpugixml-dev, libprotobuf-dev, protobuf-compiler) missing: "
                 "seamstream_rsi_sim and seamstream_egm_sim are not built")
  return()
endif()
if(TARGET pugixml::pugixml)
  set(ROBOT_SIM_PUGIXML pugixml::pugixml)
else()
  set(ROBOT_SIM_PUGIXML pugixml)
endif()

protobuf_generate_cpp(ROBOT_SIM_PROTO_SRCS ROBOT_SIM_PROTO_HDRS egm_sim.proto)
add_library(robot_sim_egm_proto STATIC ${ROBOT_SIM_PROTO_SRCS})
target_include_directories(robot_sim_egm_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(robot_sim_egm_proto PUBLIC protobuf::libprotobuf)

add_library(robot_sim_common STATIC sim_common.cpp)
target_compile_options(robot_sim_common PRIVATE ${SEAMSTREAM_HOST_WARNINGS})

add_executable(seamstream_rsi_sim rsi_sim.cpp)
target_compile_options(seamstream_rsi_sim PRIVATE ${SEAMSTREAM_HOST_WARNINGS})
target_link_libraries(seamstream_rsi_sim PRIVATE robot_sim_common ${ROBOT_SIM_PUGIXML})

add_executable(seamstream_egm_sim egm_sim.cpp)
target_compile_options(seamstream_egm_sim PRIVATE ${SEAMSTREAM_HOST_WARNINGS})
target_link_libraries(seamstream_egm_sim PRIVATE robot_sim_common robot_sim_egm_proto)

# A stand-in sensor for the self-test: answers constant corrections.
add_executable(robot_sim_test_responder test_responder.cpp)
target_compile_options(robot_sim_test_responder PRIVATE ${SEAMSTREAM_HOST_WARNINGS})
target_link_libraries(robot_sim_test_responder PRIVATE robot_sim_egm_proto ${ROBOT_SIM_PUGIXML})

foreach(t robot_sim_egm_proto robot_sim_common seamstream_rsi_sim seamstream_egm_sim robot_sim_test_responder)
  seamstream_unsanitized(${t})  # a peer (the top CMakeLists.txt says why)
endforeach()

if(SEAMSTREAM_TESTS)
  enable_testing()
  add_test(NAME robot_sim_self_test
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/self_test.sh $<TARGET_FILE:seamstream_rsi_sim>
                   $<TARGET_FILE:seamstream_egm_sim> $<TARGET_FILE:robot_sim_test_responder>)
  set_tests_properties(robot_sim_self_test PROPERTIES TIMEOUT 180 RUN_SERIAL TRUE)
endif()
