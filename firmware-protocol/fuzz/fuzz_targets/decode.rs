//! Feeds arbitrary bytes in arbitrary chunk sizes to the decoder and checks
//! its invariants: no panic, every decoded frame re-encodes to the very bytes
//! it was decoded from and decodes again to the same frame, byte accounting
//! adds up, and the events do not depend on the chunking.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../../tests/support/mod.rs"]
mod support;

fuzz_target!(|data: &[u8]| {
    let (chunks, stream) = support::split_fuzz_input(data);
    support::check_chunking_independent(stream, &chunks);
});
