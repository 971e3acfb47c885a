//! Any bytes as a teaching-data MCAP file: an error or teaching data, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use manyhands_teacher::demo::read_teaching_mcap;

fuzz_target!(|data: &[u8]| {
    let _ = read_teaching_mcap(data, "fuzz.mcap");
});
