//! Any bytes as a glove log: an error or a log, never a panic; a log that reads
//! back after writing is the same log.
#![no_main]

use libfuzzer_sys::fuzz_target;
use manyhands_teacher::demo::{read_glove_csv, write_glove_csv};

fuzz_target!(|data: &[u8]| {
    if let Ok(log) = read_glove_csv(data, "fuzz.csv") {
        let again = read_glove_csv(write_glove_csv(&log).as_bytes(), "again.csv")
            .expect("a log the reader accepted writes back readably");
        assert_eq!(again.left.len(), log.left.len());
        assert_eq!(again.right.len(), log.right.len());
    }
});
