//! Fuzz target: the batch manifest parser on arbitrary text must return an
//! error or a plan, never panic. Relative paths point into an empty folder.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = asperity::batch::Plan::from_str(text, std::path::Path::new("/nonexistent/asperity-fuzz/m.toml"));
    }
});
