# libFuzzer target for the configuration readers (added by the top-level option SIGRAN_FUZZ, Clang only;
# run by scripts/run-fuzz.sh). The library is compiled with the address and undefined-behaviour
# sanitizers and libFuzzer's coverage instrumentation, so that a reader's bug stops the fuzzer where it
# happens; every program linking it (the command-line program too) then links the sanitizer runtimes.
set(SIGRAN_FUZZ_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
target_compile_options(sigran PRIVATE ${SIGRAN_FUZZ_SANITIZERS} -fsanitize=fuzzer-no-link)
target_link_options(sigran PUBLIC -fsanitize=address,undefined)

add_executable(fuzz_config fuzz_config.cpp)
target_link_libraries(fuzz_config PRIVATE sigran sigran_warnings)
target_compile_options(fuzz_config PRIVATE ${SIGRAN_FUZZ_SANITIZERS} -fsanitize=fuzzer)
target_link_options(fuzz_config PRIVATE -fsanitize=fuzzer,address,undefined)
