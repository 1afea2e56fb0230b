//! Fuzz target: the gsf reader on arbitrary bytes must return, never panic or hang.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    asperity::io::fuzzing::gsf(data);
});
