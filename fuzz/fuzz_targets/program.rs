//! Any bytes as a `.fleet` program (a file handed to the master, or fetched by an
//! agent): refused with a reason (layout, hash, label, payload, verification) or
//! decoded and verified, never a panic and never an allocation beyond the limit.
#![no_main]

use libfuzzer_sys::fuzz_target;
use manyhands_shared::program::decode_program;

fuzz_target!(|data: &[u8]| {
    let _ = decode_program(data);
});
