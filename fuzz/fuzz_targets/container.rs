//! Fuzz target `container`: see `articulate_tests::fuzzing::container` (tests/fuzzing.rs).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    articulate_tests::fuzzing::container(data);
});
