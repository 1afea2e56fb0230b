//! Fuzz target: the x3p reader on arbitrary bytes must return, never panic or hang.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    asperity::io::fuzzing::x3p(data);
});
