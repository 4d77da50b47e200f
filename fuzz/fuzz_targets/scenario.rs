//! Scenario TOML -> parse -> validate -> the averaged theory -> a short bounded run -> the
//! window analysis (`src/harness.rs` says what must hold).
#![no_main]

#[path = "../src/harness.rs"]
#[allow(dead_code)]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::scenario(data));
