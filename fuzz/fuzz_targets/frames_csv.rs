//! Any bytes as video frame times: an error or frames, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use manyhands_teacher::demo::read_frames_csv;

fuzz_target!(|data: &[u8]| {
    let _ = read_frames_csv(data, "fuzz.csv");
});
