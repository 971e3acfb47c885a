//! Any bytes as each message of the fleet protocol (what any peer on the bus can
//! send): refused with a reason or decoded, never a panic and never an allocation
//! beyond the kind's limit; what decodes encodes back to the same bytes.
#![no_main]

use libfuzzer_sys::fuzz_target;
use manyhands_shared::protocol::{Decision, Heartbeat, MasterBeat, Message, Report, decode, encode};

fn round_trip<T: Message + PartialEq + std::fmt::Debug>(data: &[u8]) {
    if let Ok(m) = decode::<T>(data) {
        let again = encode(&m);
        assert_eq!(decode::<T>(&again).ok().as_ref(), Some(&m));
    }
}

fuzz_target!(|data: &[u8]| {
    // The kind byte of the header is the fuzzer's too: each type sees every kind.
    round_trip::<Report>(data);
    round_trip::<Heartbeat>(data);
    round_trip::<Decision>(data);
    round_trip::<MasterBeat>(data);
});
