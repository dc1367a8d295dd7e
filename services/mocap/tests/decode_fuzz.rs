//! The NatNet decoder never panics on any bytes, and rejects what is no frame.

use mocap::decode_frame;
use natnet::Version;
use proptest::prelude::*;

const V3_1: Version = Version::new(3, 1, 0, 0);

proptest! {
    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        let _ = decode_frame(&bytes, V3_1, 1e9);
        let _ = decode_frame(&bytes, Version::V4_1, 1e9);
    }

    #[test]
    fn a_frame_header_with_random_payload_never_panics(payload in proptest::collection::vec(any::<u8>(), 0..256)) {
        let mut bytes = vec![7, 0];
        bytes.extend_from_slice(&(payload.len() as u16).to_le_bytes());
        bytes.extend_from_slice(&payload);
        if let Ok(frame) = decode_frame(&bytes, V3_1, 1e9) {
            for body in frame.bodies {
                prop_assert!(body.position_m.iter().chain(&body.orientation_wxyz).all(|v| v.is_finite()));
            }
        }
    }
}

#[test]
fn empty_and_short_datagrams_are_errors() {
    assert!(decode_frame(&[], V3_1, 1e9).is_err());
    assert!(decode_frame(&[7, 0, 0, 0], V3_1, 1e9).is_err());
}
