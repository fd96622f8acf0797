//! Fuzz target `bodies`: see `articulate_tests::fuzzing::bodies` (tests/fuzzing.rs).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    articulate_tests::fuzzing::bodies(data);
});
