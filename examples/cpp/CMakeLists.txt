# C++ host of easc's two layers through the C ABI (crates/easc-capi), with GoogleTest tests.
# Built and run by scripts/test-capi.sh:
#   cmake -S examples/cpp -B <build> -DEASC_CAPI_LIB=<target>/release/libeasc_capi.a
#   cmake --build <build> && <build>/easc_capi_tests
cmake_minimum_required(VERSION 3.16)
project(easc_capi_example CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

set(EASC_CAPI_LIB "" CACHE FILEPATH "the static library of crates/easc-capi (libeasc_capi.a)")
if(NOT EXISTS "${EASC_CAPI_LIB}")
  message(FATAL_ERROR "EASC_CAPI_LIB = '${EASC_CAPI_LIB}' does not exist: build it with "
                      "`cargo build --release -p easc-capi` and pass its path")
endif()

find_package(Threads REQUIRED)
find_package(GTest REQUIRED)

add_library(easc_capi STATIC IMPORTED)
set_target_properties(easc_capi PROPERTIES
  IMPORTED_LOCATION "${EASC_CAPI_LIB}"
  INTERFACE_INCLUDE_DIRECTORIES "${CMAKE_CURRENT_SOURCE_DIR}/../../crates/easc-capi/include")
# what a Rust static library needs from the C runtime on Linux
target_link_libraries(easc_capi INTERFACE Threads::Threads ${CMAKE_DL_LIBS} m)

add_executable(easc_capi_tests test_capi.cpp)
target_include_directories(easc_capi_tests PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
target_compile_options(easc_capi_tests PRIVATE -Wall -Wextra -Werror)
target_link_libraries(easc_capi_tests PRIVATE easc_capi GTest::gtest)
