//! Fuzz target `edgelist`: see `articulate_tests::fuzzing::edgelist` (tests/fuzzing.rs).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    articulate_tests::fuzzing::edgelist(data);
});
