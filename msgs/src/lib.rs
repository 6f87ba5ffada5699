//! The wire of the swarm: every message type, one `encode`/`decode` pair, the protocol
//! version, and the service names, built in one place.
//!
//! Every control and report message is `postcard(version: u16, run: u64, body)`. [`decode`]
//! rejects another protocol version, another run, and trailing bytes; the caller counts and
//! drops what fails. The field payloads (windows, neighbour exchanges) have a fixed
//! little-endian layout with the same checks, written and read in shared memory in place
//! ([`layout`]).

pub mod alloc;
#[cfg(feature = "ipc")]
pub mod board;
pub mod bounds;
pub mod exit;
pub mod grid;
pub mod hosts;
#[cfg(feature = "ipc")]
pub mod ipc;
pub mod layout;
pub mod progress;
pub mod scenario;
pub mod service;
pub mod sight;
pub mod view;
pub mod wire;

pub use glam::DVec2;
pub use grid::{Cell, Heading, Rect, TileId, Tiling};
pub use scenario::{Scenario, ScenarioError, Strategy};
pub use wire::*;

use serde::Serialize;

/// Bumped whenever any message layout changes.
pub const PROTOCOL_VERSION: u16 = 14;

/// Why a message was not accepted.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum WireError {
    #[error("message does not decode: {0}")]
    Malformed(String),
    #[error("message has protocol version {got}, expected {expected}")]
    Version { got: u16, expected: u16 },
    #[error("message belongs to run {got:#018x}, not {expected:#018x}")]
    OtherRun { got: u64, expected: u64 },
    #[error("message has {0} trailing bytes")]
    Trailing(usize),
}

/// Encode `body` for run `run`.
pub fn encode<T: Serialize>(run: u64, body: &T) -> Vec<u8> {
    postcard::to_stdvec(&(PROTOCOL_VERSION, run, body)).expect("postcard encoding to a Vec cannot fail")
}

/// [`encode`] into `buf`, replacing what it held but keeping its allocation (senders reuse
/// one buffer, so that a step's messages allocate nothing).
pub fn encode_into<T: Serialize>(run: u64, body: &T, buf: &mut Vec<u8>) {
    buf.clear();
    let v = std::mem::take(buf);
    *buf = postcard::to_extend(&(PROTOCOL_VERSION, run, body), v).expect("postcard encoding to a Vec cannot fail");
}

/// Decode a message of run `run`: version, run and length are all checked. `T` may borrow
/// from `bytes` (as a [`GatewayBatch`] does).
pub fn decode<'a, T: serde::Deserialize<'a>>(run: u64, bytes: &'a [u8]) -> Result<T, WireError> {
    let ((version, got_run), rest): ((u16, u64), &[u8]) =
        postcard::take_from_bytes(bytes).map_err(|e| WireError::Malformed(e.to_string()))?;
    if version != PROTOCOL_VERSION {
        return Err(WireError::Version { got: version, expected: PROTOCOL_VERSION });
    }
    if got_run != run {
        return Err(WireError::OtherRun { got: got_run, expected: run });
    }
    let (body, rest): (T, &[u8]) = postcard::take_from_bytes(rest).map_err(|e| WireError::Malformed(e.to_string()))?;
    if !rest.is_empty() {
        return Err(WireError::Trailing(rest.len()));
    }
    Ok(body)
}

/// The run id carried by every message: a stable 64-bit FNV-1a hash of the run name.
pub fn run_id(run_name: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in run_name.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The sensor window: offsets `(dx, dy)` with `dx^2 + dy^2 <= r^2`, `dy` outer, `dx` inner.
/// A [`Window`] carries the in-map cells of these offsets, in this order.
pub fn window_offsets(r: i32) -> Vec<(i32, i32)> {
    let mut v = Vec::new();
    for dy in -r..=r {
        for dx in -r..=r {
            if dx * dx + dy * dy <= r * r {
                v.push((dx, dy));
            }
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::{any, prop_assert_eq, proptest};

    #[test]
    fn golden_bytes_pin_the_format() {
        let run = 0x0102_0304_0506_0708;
        let m =
            UavRequest::Query { step: 300, state: UavState { uav: 3, cell: Cell::new(1, -1), heading: Heading::NW, route: 0, nav: None } };
        // version 13, run (varint), variant 1, step 300 = ac 02, uav 3, x 1 = zigzag 02,
        // y -1 = zigzag 01, heading NW = 3, route 0, nav None = 0.
        assert_eq!(
            encode(run, &m),
            vec![0x0e, 0x88, 0x8e, 0x98, 0xa8, 0xc0, 0xe0, 0x80, 0x81, 0x01, 0x01, 0xac, 0x02, 0x03, 0x02, 0x01, 0x03, 0x00, 0x00]
        );
        // a report with the next query: variant 2, step 4, uav 1, from (0, 0), to (1, 0) =
        // zigzag 02 00, heading NW = 3, mode Info = 1, route 0, nav None
        let m = Move {
            step: 4,
            uav: 1,
            from: Cell::new(0, 0),
            to: Cell::new(1, 0),
            heading: Heading::NW,
            mode: Mode::Info,
            route: 0,
            nav: None,
        };
        assert_eq!(encode(7, &UavRequest::Advance(m)), vec![0x0e, 0x07, 0x02, 0x04, 0x01, 0x00, 0x00, 0x02, 0x00, 0x03, 0x01, 0x00, 0x00]);
        let c = Control::RunUntil(5);
        assert_eq!(encode(7, &c), vec![0x0e, 0x07, 0x00, 0x05]);
        // a beacon: version, run 7, step 9, Some, pos and vel as little-endian f64 pairs,
        // arrived = 1
        let b = Beacon { step: 9, nav: Some(Nav { pos: DVec2::new(1.5, -2.0), vel: DVec2::new(0.25, 0.0), arrived: true }) };
        let mut want = vec![0x0e, 0x07, 0x09, 0x01];
        for f in [1.5f64, -2.0, 0.25, 0.0] {
            want.extend(f.to_le_bytes());
        }
        want.push(0x01);
        assert_eq!(encode(7, &b), want);
    }

    #[test]
    fn golden_bytes_pin_the_gateway_batch() {
        use crate::hosts::{EventRoute, TopicRoute};
        let payload = [0xaa, 0xbb];
        let b = GatewayBatch {
            from: 1,
            pid: 2,
            sent_ns: 3,
            frames: vec![
                Frame::Publish { route: TopicRoute::Control, origin: 4, bytes: &payload },
                Frame::Notify(EventRoute::Orchestrator),
            ],
        };
        // version 13, run 7, from 1, pid 2, sent 3, 2 frames: Publish (0) Control (0) origin 4,
        // 2 bytes aa bb; Notify (4) Orchestrator (2)
        assert_eq!(encode(7, &b), vec![0x0e, 0x07, 0x01, 0x02, 0x03, 0x02, 0x00, 0x00, 0x04, 0x02, 0xaa, 0xbb, 0x04, 0x02]);
    }

    #[test]
    fn golden_bytes_pin_the_dense_arrays() {
        let strip = Strip {
            to: TileId::new(1, 0),
            rect: Rect::new(2, 3, 2, 1),
            tau: vec![1.5, -0.25],
            eps: vec![],
            sigma: vec![2.0, 0.0],
            known: vec![true, false],
            targets: vec![],
            nav: vec![],
        };
        // to (1, 0); rect x0 2, y0 3, w 2, h 1 (zigzag 04 06 04 02); tau: 16 bytes, the two
        // values little-endian; eps: none; sigma: 16 bytes; known: 2 bytes 01 00; no
        // targets; nav: none
        let mut want = vec![0x01, 0x00, 0x04, 0x06, 0x04, 0x02, 0x10];
        want.extend(1.5f64.to_le_bytes());
        want.extend((-0.25f64).to_le_bytes());
        want.extend([0x00, 0x10]);
        want.extend(2.0f64.to_le_bytes());
        want.extend(0.0f64.to_le_bytes());
        want.extend([0x02, 0x01, 0x00, 0x00, 0x00]);
        assert_eq!(postcard::to_stdvec(&strip).unwrap(), want);
        assert_eq!(postcard::from_bytes::<Strip>(&want), Ok(strip.clone()));
        // a field of 7 bytes is no array of f64, a flag 2 is no bool
        let mut short = want.clone();
        short[6] = 0x0f;
        short.remove(7);
        assert!(postcard::from_bytes::<Strip>(&short).is_err());
        let mut flag = want.clone();
        let k = want.len() - 4;
        assert_eq!(flag[k], 0x01);
        flag[k] = 0x02;
        assert!(postcard::from_bytes::<Strip>(&flag).is_err());
    }

    #[test]
    fn encode_into_writes_what_encode_returns() {
        let mut buf = vec![0xaa; 100];
        let m = Control::Rollback { epoch: 3, step: 400 };
        encode_into(9, &m, &mut buf);
        assert_eq!(buf, encode(9, &m));
        encode_into(9, &Control::Shutdown, &mut buf);
        assert_eq!(decode::<Control>(9, &buf), Ok(Control::Shutdown));
    }

    #[test]
    fn rejects_version_run_and_trailing_bytes() {
        let bytes = encode(7, &Control::Shutdown);
        assert_eq!(decode::<Control>(7, &bytes), Ok(Control::Shutdown));
        assert!(matches!(decode::<Control>(8, &bytes), Err(WireError::OtherRun { .. })));
        let mut v = bytes.clone();
        let other = PROTOCOL_VERSION + 1;
        v[0] = other as u8;
        assert!(matches!(decode::<Control>(7, &v), Err(WireError::Version { got, .. }) if got == other));
        let mut t = bytes.clone();
        t.push(0);
        assert_eq!(decode::<Control>(7, &t), Err(WireError::Trailing(1)));
        assert!(matches!(decode::<Control>(7, &bytes[..2]), Err(WireError::Malformed(_))));
        assert!(matches!(decode::<UavRequest>(7, &[PROTOCOL_VERSION as u8, 7, 0xff, 0xff]), Err(WireError::Malformed(_))));
    }

    #[test]
    fn window_offsets_radius_four() {
        let w = window_offsets(4);
        assert_eq!(w.len(), 49);
        assert_eq!(w[0], (0, -4));
        assert!(w.contains(&(0, 0)));
    }

    proptest! {
        #[test]
        fn gateway_batches_round_trip_with_their_bytes(payloads in proptest::collection::vec(proptest::collection::vec(any::<u8>(), 0..300), 1..8), run in any::<u64>(), seq in any::<u64>()) {
            use crate::hosts::{EndpointRoute, EventRoute, TopicRoute};
            let t = TileId::new(2, 1);
            let mut frames = Vec::new();
            for (i, p) in payloads.iter().enumerate() {
                frames.push(match i % 4 {
                    0 => Frame::Publish { route: TopicRoute::Neighbours(t), origin: i as u32, bytes: p },
                    1 => Frame::Request { route: EndpointRoute::Tile(t), origin: 7, seq, bytes: p },
                    2 => Frame::Response { seq, bytes: p },
                    _ => Frame::Publish { route: TopicRoute::Reports, origin: 3, bytes: p },
                });
            }
            frames.push(Frame::Done { seq });
            frames.push(Frame::Notify(EventRoute::Uav(5)));
            let b = GatewayBatch { from: 3, pid: 99, sent_ns: seq ^ 1, frames };
            let bytes = encode(run, &b);
            let back: GatewayBatch = decode(run, &bytes).unwrap();
            prop_assert_eq!(&back, &b);
            // the forwarded bytes come out exactly as they went in
            for (f, p) in back.frames.iter().zip(&payloads) {
                match f {
                    Frame::Publish { bytes, .. } | Frame::Request { bytes, .. } | Frame::Response { bytes, .. } => prop_assert_eq!(*bytes, p.as_slice()),
                    _ => {}
                }
            }
        }

        #[test]
        fn garbage_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
            let _ = decode::<GatewayBatch>(7, &bytes);
            let _ = decode::<StepReport>(7, &bytes);
            let _ = decode::<UavRequest>(7, &bytes);
            let _ = layout::WindowRef::parse(7, &bytes);
            let _ = layout::ExchangeRef::parse(7, &bytes);
            let _ = decode::<Stamped<Beacon>>(7, &bytes);
        }
    }
}
