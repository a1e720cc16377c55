# libFuzzer harnesses (issue 13, item 3): one per reader of outside input. Built by the fuzz
# preset (clang, every library instrumented, ASan + UBSan); run by scripts/fuzz.sh.
function(photongate_fuzzer name)
  cmake_parse_arguments(F "" "" "LIBS" ${ARGN})
  add_executable(${name} ${name}.cpp)
  target_include_directories(${name} PRIVATE ${PHOTONGATE_INCLUDE_ROOT})
  target_link_libraries(${name} PRIVATE ${F_LIBS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

photongate_fuzzer(fuzz_las LIBS photongate_products)
photongate_fuzzer(fuzz_config LIBS photongate_detect photongate_sim)
photongate_fuzzer(fuzz_trajectory LIBS photongate_sim)
photongate_fuzzer(fuzz_obj LIBS photongate_sim)
photongate_fuzzer(fuzz_cube LIBS photongate_sim HDF5::HDF5)
add_custom_target(fuzzers DEPENDS fuzz_las fuzz_config fuzz_trajectory fuzz_obj fuzz_cube)

# `ctest -L fuzz` in build/fuzz: each harness for 60 s (scripts/fuzz.sh; the cube harness needs
# the release build's photongate for its base cube).
foreach(n las config trajectory obj cube)
  add_test(NAME Fuzz.${n} COMMAND bash ${PHOTONGATE_INCLUDE_ROOT}/scripts/fuzz.sh 60 ${n})
  set_tests_properties(Fuzz.${n} PROPERTIES LABELS fuzz TIMEOUT 300
                       ENVIRONMENT PHOTONGATE_FUZZ_NO_BUILD=1)
endforeach()
