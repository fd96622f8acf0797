//! Fuzz target `joints`: see `articulate_tests::fuzzing::joints` (tests/fuzzing.rs).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    articulate_tests::fuzzing::joints(data);
});
