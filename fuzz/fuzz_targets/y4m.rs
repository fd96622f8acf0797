//! Fuzz target `y4m`: see `articulate_tests::fuzzing::y4m` (tests/fuzzing.rs).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    articulate_tests::fuzzing::y4m(data);
});
