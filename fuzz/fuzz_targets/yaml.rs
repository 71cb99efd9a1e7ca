#![no_main]
//! See circuitc_fuzz::yaml for what this target checks.
libfuzzer_sys::fuzz_target!(|data: &[u8]| circuitc_fuzz::yaml(data));
