//! Fuzz target: the wsxm reader on arbitrary bytes must return, never panic or hang.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    asperity::io::fuzzing::read_as(asperity::io::Format::Wsxm, data);
});
