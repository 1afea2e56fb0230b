//! Fuzz target: the text readers (matrix, XYZ, line scan) on arbitrary bytes
//! must return, never panic or hang; the ascii corpus seeds this one.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    asperity::io::fuzzing::text(data);
});
