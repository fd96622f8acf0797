//! Fuzz target `tracks`: see `articulate_tests::fuzzing::tracks` (tests/fuzzing.rs).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    articulate_tests::fuzzing::tracks(data);
});
