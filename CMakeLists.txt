cmake_minimum_required(VERSION 3.18)
# The one place the version is written: the C library (sr_version()) gets it below, the Python
# package's metadata reads it from this line (pyproject.toml).
project(stepreach VERSION 0.1.0 LANGUAGES C)

option(STEPREACH_BUILD_TESTS "Build the C tests (ctest)" ON)
option(STEPREACH_BUILD_FUZZ "Build the libFuzzer harnesses (clang; tests/fuzz/run.sh)" OFF)
set(STEPREACH_SANITIZE "" CACHE STRING "Sanitizers for every target, e.g. address,undefined")
if(STEPREACH_SANITIZE)
  add_compile_options(-fsanitize=${STEPREACH_SANITIZE} -fno-omit-frame-pointer
                      -fno-sanitize-recover=all -g)
  add_link_options(-fsanitize=${STEPREACH_SANITIZE})
endif()
if(STEPREACH_BUILD_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "STEPREACH_BUILD_FUZZ needs clang (libFuzzer), not ${CMAKE_C_COMPILER_ID}")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link) # coverage for libFuzzer in every target
endif()
set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF) # -std=c11, not gnu11; POSIX (threads, clocks) is asked for by name
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()

# SUNDIALSConfig.cmake asks for OpenMP for its OpenMP vector, which stepreach does not use: a
# compiler without OpenMP (clang without libomp) gets an empty stand-in and finds the rest.
find_package(OpenMP QUIET COMPONENTS C)
if(NOT TARGET OpenMP::OpenMP_C)
  add_library(OpenMP::OpenMP_C INTERFACE IMPORTED)
endif()
# CVODE built at -O3 by python/setup.sh (Debian's libsundials is compiled without optimisation)
# is taken first where it is there.
set(SR_SUNDIALS_PREFIX "${CMAKE_CURRENT_SOURCE_DIR}/build/sundials" CACHE PATH
  "a SUNDIALS install taken where it is there, over SUNDIALS_DIR (empty: SUNDIALS_DIR or the system's)")
if(EXISTS "${SR_SUNDIALS_PREFIX}/lib/cmake/sundials/SUNDIALSConfig.cmake")
  set(SUNDIALS_DIR "${SR_SUNDIALS_PREFIX}/lib/cmake/sundials" CACHE PATH "" FORCE)
  set(SR_SUNDIALS_RPATH "${SR_SUNDIALS_PREFIX}/lib") # the installed module finds it there
endif()
find_package(SUNDIALS 6.4 REQUIRED CONFIG
  COMPONENTS cvode nvecserial sunnonlinsolfixedpoint)
message(STATUS "stepreach: SUNDIALS ${SUNDIALS_VERSION} from ${SUNDIALS_DIR}")
find_package(NLopt 2.7 REQUIRED CONFIG)
find_package(Threads REQUIRED)

# The C library: the one list of its sources, for the Python module, the C tests and the
# libFuzzer harnesses alike.
add_library(stepreach_core STATIC
  # core: errors and messages, model objects, the option table, the parallel for
  csrc/core/sr_core.c csrc/core/sr_options.c csrc/core/sr_params.c csrc/core/sr_parfor.c
  # model: the model interface (sr_model.h), the registry and the models
  csrc/model/sr_models.c csrc/model/sr_ipfamily.c csrc/model/model_ip.c
  csrc/model/model_lip.c csrc/model/model_legmass.c csrc/model/model_user.c
  # step: the step driver, recorded polynomials, batches on threads, the structured step
  csrc/step/sr_step.c csrc/step/sr_record.c csrc/step/sr_batch.c
  csrc/step/sr_struct.c
  # regions: the region engine, one file per pass
  csrc/regions/sr_regions.c csrc/regions/sr_ivset.c csrc/regions/sr_worker.c
  csrc/regions/sr_structpath.c csrc/regions/sr_endpoint.c csrc/regions/sr_scan.c
  csrc/regions/sr_project.c csrc/regions/sr_repair.c csrc/regions/sr_preimage.c
  csrc/regions/sr_grid.c csrc/regions/sr_reuse.c csrc/regions/sr_contin.c
  csrc/regions/sr_cache.c)
# stepreach.h (the public API) at csrc/, the internal headers in the folders
target_include_directories(stepreach_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/csrc
  ${CMAKE_CURRENT_SOURCE_DIR}/csrc/core ${CMAKE_CURRENT_SOURCE_DIR}/csrc/model
  ${CMAKE_CURRENT_SOURCE_DIR}/csrc/step ${CMAKE_CURRENT_SOURCE_DIR}/csrc/regions)
target_compile_options(stepreach_core PRIVATE -Wall -Wextra)
target_compile_definitions(stepreach_core PRIVATE "SR_VERSION_STRING=\"${PROJECT_VERSION}\"" _POSIX_C_SOURCE=200809L)
target_link_libraries(stepreach_core PUBLIC
  SUNDIALS::cvode SUNDIALS::nvecserial SUNDIALS::sunnonlinsolfixedpoint
  NLopt::nlopt Threads::Threads m)

if(SKBUILD)
  # The Python extension: cffi API-mode source generated from bindings/build_ffi.py.
  find_package(Python COMPONENTS Interpreter Development.Module REQUIRED)
  set(FFI_C ${CMAKE_CURRENT_BINARY_DIR}/_stepreach_ffi.c)
  add_custom_command(
    OUTPUT ${FFI_C}
    COMMAND ${Python_EXECUTABLE} -m cffi.gen_src exec-python
            ${CMAKE_CURRENT_SOURCE_DIR}/bindings/build_ffi.py ${FFI_C}
    DEPENDS bindings/build_ffi.py csrc/stepreach.h
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
    COMMENT "cffi: generating ${FFI_C}")
  python_add_library(_stepreach_ffi MODULE WITH_SOABI ${FFI_C})
  target_link_libraries(_stepreach_ffi PRIVATE stepreach_core)
  if(SR_SUNDIALS_RPATH)
    set_target_properties(_stepreach_ffi PROPERTIES INSTALL_RPATH "${SR_SUNDIALS_RPATH}")
  endif()
  install(TARGETS _stepreach_ffi DESTINATION stepreach)
endif()

if(STEPREACH_BUILD_TESTS AND NOT SKBUILD)
  enable_testing()
  foreach(t test_ip_step test_errors test_path_constraint test_regions test_kept_maps
            test_api_contract test_options test_params test_sr_ivset
            test_sr_grid test_sr_record test_sr_repair test_sr_batch test_sr_parfor
            test_sr_struct test_sr_structpath test_sr_scan
            test_sr_endpoint test_sr_project test_sr_preimage
            test_sr_worker test_sr_reuse test_sr_cache test_certificates test_sr_contin)
    add_executable(${t} tests/c/${t}.c)
    target_link_libraries(${t} PRIVATE stepreach_core)
    add_test(NAME ${t} COMMAND ${t})
  endforeach()
  # allocation failures, through the GNU linker's --wrap (the library linked statically)
  if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
    add_executable(test_alloc_failures tests/c/test_alloc_failures.c)
    target_link_libraries(test_alloc_failures PRIVATE stepreach_core
                          "-Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc")
    add_test(NAME test_alloc_failures COMMAND test_alloc_failures)
  endif()
  # the fuzz corpus, replayed without libFuzzer (tests/fuzz/run.sh does the fuzzing)
  foreach(h fuzz_step fuzz_regions)
    add_executable(${h}_replay tests/fuzz/${h}.c tests/fuzz/replay_main.c)
    target_include_directories(${h}_replay PRIVATE tests/fuzz)
    target_link_libraries(${h}_replay PRIVATE stepreach_core)
    add_test(NAME ${h}_replay COMMAND ${h}_replay ${CMAKE_CURRENT_SOURCE_DIR}/tests/fuzz/corpus/${h})
  endforeach()
endif()

if(STEPREACH_BUILD_FUZZ)
  foreach(h fuzz_step fuzz_regions)
    add_executable(${h} tests/fuzz/${h}.c)
    target_include_directories(${h} PRIVATE tests/fuzz)
    target_link_libraries(${h} PRIVATE stepreach_core)
    target_compile_options(${h} PRIVATE -fsanitize=fuzzer)
    target_link_options(${h} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()
