//! `map.state` decoding from arbitrary payloads: the input is compressed and framed with the
//! magic and a valid checksum, so the fuzzer reaches the payload decoder (a bit flip of a real
//! file stops at the checksum). Never panic, never allocate without bound; a state that decodes
//! encodes to bytes that decode to the same state again.
#![no_main]

use libfuzzer_sys::fuzz_target;
use matmap_data::manifest::fnv1a64;
use matmap_mapping::state::{MAGIC, MapState};

fuzz_target!(|data: &[u8]| {
    let payload = lz4_flex::compress_prepend_size(data);
    let mut bytes = MAGIC.to_vec();
    bytes.extend(fnv1a64(&payload).to_le_bytes());
    bytes.extend(&payload);
    if let Ok(state) = MapState::decode(&bytes) {
        let again = state.view().encode();
        let back = MapState::decode(&again).expect("an encoded state decodes");
        assert_eq!(back.view().encode(), again);
    }
});
