//! Fuzz target `graph`: see `articulate_tests::fuzzing::graph` (tests/fuzzing.rs).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    articulate_tests::fuzzing::graph(data);
});
