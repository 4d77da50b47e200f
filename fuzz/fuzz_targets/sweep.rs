//! Sweep description TOML -> parse -> validate -> plan -> the scenarios of its first and last
//! points (`src/harness.rs` says what must hold).
#![no_main]

#[path = "../src/harness.rs"]
#[allow(dead_code)]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::sweep(data));
