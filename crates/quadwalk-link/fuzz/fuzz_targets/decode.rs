//! Arbitrary bytes into `Decoder::<HostMessage>` and `Decoder::<Report>`, as a received stream
//! and as the body of a packet with a correct CRC; whatever decodes must encode again and
//! round-trip bit for bit, and `decode` must agree with the decoder. The checks are
//! `quadwalk_link::fuzzing::check_input`, the same the property tests in `tests/corrupt.rs` run.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(violation) = quadwalk_link::fuzzing::check_input(data) {
        panic!("{violation}");
    }
});
