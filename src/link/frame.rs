//! The binary step frame of heli-link (the layout is specified once, in
//! [`super::protocol`]'s module doc, *Framing* and *Step*): writing a step
//! request, reading a step reply, and finding where a message ends in the
//! byte stream (a frame by its length prefix, a JSON line by its line end).
//!
//! The step is the hot path (one frame per controller period): the request
//! is written into a reused buffer and the reply read into a reused
//! [`State`], so a frame allocates nothing. A reply comes from another
//! process, so reading one never panics: its kind, length, frame counter and
//! values are all checked.

use super::protocol::{Commands, State, COMMAND_FIELDS, MAX_LINE_BYTES};
use thiserror::Error;

/// The first byte of every frame (a JSON line never begins with NUL).
pub const FRAME_MARK: u8 = 0x00;
/// The kind byte of a step request.
pub const STEP_REQUEST: u8 = b's';
/// The kind byte of a step reply.
pub const STEP_REPLY: u8 = b'S';
/// Mark, kind and the u32 payload length.
pub const HEADER_BYTES: usize = 6;
/// A step request's payload: the frame counter and the commands.
pub const REQUEST_PAYLOAD_BYTES: usize = 8 + 8 * COMMAND_FIELDS.len();

/// A step reply's payload for `fields` state fields: the frame counter, the
/// time and the state.
pub const fn reply_payload_bytes(fields: usize) -> usize {
    16 + 8 * fields
}

/// Why a step frame could not be written or read.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PacketError {
    #[error("command {index} ({name}) is {value}, not a finite number", name = COMMAND_FIELDS.get(*index).unwrap_or(&"?"))]
    NonFiniteCommand { index: usize, value: f64 },
    #[error("{got} bytes, shorter than a frame header ({HEADER_BYTES} bytes)")]
    Short { got: usize },
    #[error("first byte {got:#04x}, expected {FRAME_MARK:#04x} (a binary step frame)")]
    NotAFrame { got: u8 },
    #[error("frame kind {got:#04x}, expected {STEP_REPLY:#04x} ('S', a step reply)")]
    WrongKind { got: u8 },
    #[error(
        "the frame announces {got} payload bytes, expected {expected} (16 + 8 per state field)"
    )]
    WrongLength { expected: usize, got: usize },
    #[error("the frame holds {got} payload bytes but announces {announced}")]
    Truncated { announced: usize, got: usize },
    #[error("frame number is {got}, expected {expected}")]
    WrongFrame { expected: u64, got: u64 },
    #[error("the time t_s is {value}, not a finite number")]
    NonFiniteTime { value: f64 },
    #[error(
        "state value {index} is {value}: a host sends a non-finite value as NaN, never an infinity"
    )]
    Infinite { index: usize, value: f64 },
}

/// Why the bytes received so far cannot be the start of one message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum FramingError {
    #[error("a frame announces {announced} payload bytes, over the {MAX_LINE_BYTES}-byte limit")]
    FrameTooLong { announced: usize },
    #[error("no line end within {got} bytes")]
    LineTooLong { got: usize },
}

/// Where the message at the start of `buf` ends (one past its last byte),
/// or `None` while it is incomplete. A frame ends where its length prefix
/// says; a line after its `\n`, searched for from `scanned` on (the bytes
/// before it are known to hold none).
pub fn message_end(buf: &[u8], scanned: usize) -> Result<Option<usize>, FramingError> {
    match buf.first() {
        None => Ok(None),
        Some(&FRAME_MARK) => {
            let Some(len) = buf.get(2..HEADER_BYTES) else {
                return Ok(None);
            };
            let mut le = [0u8; 4];
            le.copy_from_slice(len);
            let announced = u32::from_le_bytes(le) as usize;
            if announced > MAX_LINE_BYTES {
                return Err(FramingError::FrameTooLong { announced });
            }
            let end = HEADER_BYTES + announced;
            Ok((buf.len() >= end).then_some(end))
        }
        Some(_) => {
            let from = scanned.min(buf.len());
            match buf[from..].iter().position(|&b| b == b'\n') {
                Some(i) => Ok(Some(from + i + 1)),
                None if buf.len() > MAX_LINE_BYTES => {
                    Err(FramingError::LineTooLong { got: buf.len() })
                }
                None => Ok(None),
            }
        }
    }
}

/// Writes the step request for frame `k` into `buf` (cleared first).
/// Never allocates once `buf` has grown to a frame's size.
pub fn encode_step(buf: &mut Vec<u8>, k: u64, commands: &Commands) -> Result<(), PacketError> {
    if let Some((index, &value)) = commands.iter().enumerate().find(|(_, c)| !c.is_finite()) {
        return Err(PacketError::NonFiniteCommand { index, value });
    }
    buf.clear();
    buf.extend_from_slice(&[FRAME_MARK, STEP_REQUEST]);
    buf.extend_from_slice(&(REQUEST_PAYLOAD_BYTES as u32).to_le_bytes());
    buf.extend_from_slice(&k.to_le_bytes());
    for c in commands {
        buf.extend_from_slice(&c.to_le_bytes());
    }
    Ok(())
}

/// Writes the step reply for frame `k` into `buf` (cleared first), as the
/// host writes it (`struct.pack`): for benchmarks and tests of the reader,
/// since heli itself only reads replies.
pub fn encode_step_reply(buf: &mut Vec<u8>, k: u64, t_s: f64, x: &[f64]) {
    buf.clear();
    buf.extend_from_slice(&[FRAME_MARK, STEP_REPLY]);
    // A state too long for a frame gets a length the reader refuses.
    let len = u32::try_from(reply_payload_bytes(x.len())).unwrap_or(u32::MAX);
    buf.extend_from_slice(&len.to_le_bytes());
    buf.extend_from_slice(&k.to_le_bytes());
    buf.extend_from_slice(&t_s.to_le_bytes());
    for v in x {
        buf.extend_from_slice(&v.to_le_bytes());
    }
}

/// Reads the step reply `msg` (one whole frame) into `out`, checking that
/// it is a reply frame of exactly `out.x.len()` state values for frame
/// `expected_k`, with a finite time and no infinity. NaN reads as NaN. On
/// error `out` may be partly overwritten.
pub fn parse_step_reply(msg: &[u8], expected_k: u64, out: &mut State) -> Result<(), PacketError> {
    let Some((header, payload)) = msg.split_at_checked(HEADER_BYTES) else {
        return Err(PacketError::Short { got: msg.len() });
    };
    if header[0] != FRAME_MARK {
        return Err(PacketError::NotAFrame { got: header[0] });
    }
    if header[1] != STEP_REPLY {
        return Err(PacketError::WrongKind { got: header[1] });
    }
    let announced = u32::from_le_bytes([header[2], header[3], header[4], header[5]]) as usize;
    let expected = reply_payload_bytes(out.x.len());
    if announced != expected {
        return Err(PacketError::WrongLength {
            expected,
            got: announced,
        });
    }
    if payload.len() != announced {
        return Err(PacketError::Truncated {
            announced,
            got: payload.len(),
        });
    }
    // The length is checked: every 8-byte word below exists.
    let mut words = payload.chunks_exact(8).map(|w| {
        let mut b = [0u8; 8];
        b.copy_from_slice(w);
        b
    });
    let k = words.next().map(u64::from_le_bytes).unwrap_or_default();
    if k != expected_k {
        return Err(PacketError::WrongFrame {
            expected: expected_k,
            got: k,
        });
    }
    let t_s = words.next().map(f64::from_le_bytes).unwrap_or(f64::NAN);
    if !t_s.is_finite() {
        return Err(PacketError::NonFiniteTime { value: t_s });
    }
    for (index, (slot, w)) in out.x.iter_mut().zip(words).enumerate() {
        let value = f64::from_le_bytes(w);
        if value.is_infinite() {
            return Err(PacketError::Infinite { index, value });
        }
        *slot = value;
    }
    out.k = k;
    out.t_s = t_s;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn reply(k: u64, t_s: f64, x: &[f64]) -> Vec<u8> {
        let mut b = Vec::new();
        encode_step_reply(&mut b, k, t_s, x);
        b
    }

    fn parse(msg: &[u8], k: u64, n: usize) -> Result<State, PacketError> {
        let mut s = State::with_fields(n);
        parse_step_reply(msg, k, &mut s).map(|()| s)
    }

    #[test]
    fn encodes_the_request_in_the_documented_layout() {
        let mut buf = Vec::new();
        encode_step(&mut buf, 0x0102, &[1.0, -2.0, 0.5, 0.0]).unwrap();
        // The protocol doc's 46 bytes: 00 73, length 40, k, four f64s
        // (1.0 is 0x3ff0000000000000, little-endian).
        assert_eq!(buf.len(), 46);
        assert_eq!(&buf[..6], &[0x00, 0x73, 40, 0, 0, 0]);
        assert_eq!(&buf[6..14], &[0x02, 0x01, 0, 0, 0, 0, 0, 0]);
        assert_eq!(&buf[14..22], &[0, 0, 0, 0, 0, 0, 0xf0, 0x3f]);
        assert_eq!(message_end(&buf, 0), Ok(Some(46)));
    }

    #[test]
    fn rejects_non_finite_commands() {
        let mut buf = Vec::new();
        let err = encode_step(&mut buf, 0, &[0.0, f64::NAN, 0.0, 0.0]).unwrap_err();
        assert!(matches!(err, PacketError::NonFiniteCommand { index: 1, value } if value.is_nan()));
        let err = encode_step(&mut buf, 0, &[0.0, 0.0, 0.0, f64::INFINITY]).unwrap_err();
        assert!(matches!(
            err,
            PacketError::NonFiniteCommand { index: 3, .. }
        ));
        assert!(err.to_string().contains("delta_ped_rad"), "{err}");
    }

    #[test]
    fn reads_a_reply_with_nan_and_refuses_infinity() {
        let s = parse(&reply(7, 0.07, &[1.5, f64::NAN, -0.0]), 7, 3).unwrap();
        assert_eq!((s.k, s.t_s), (7, 0.07));
        assert_eq!(s.x[0], 1.5);
        assert!(s.x[1].is_nan());
        assert!(s.x[2] == 0.0 && s.x[2].is_sign_negative());
        assert_eq!(
            parse(&reply(7, 0.07, &[1.5, f64::NEG_INFINITY, 0.0]), 7, 3),
            Err(PacketError::Infinite {
                index: 1,
                value: f64::NEG_INFINITY
            })
        );
        for t in [f64::NAN, f64::INFINITY] {
            assert!(matches!(
                parse(&reply(7, t, &[0.0]), 7, 1),
                Err(PacketError::NonFiniteTime { .. })
            ));
        }
    }

    #[test]
    fn names_what_is_wrong_with_a_bad_reply() {
        let good = reply(3, 0.03, &[1.0, 2.0]);
        assert_eq!(
            parse(&reply(4, 0.03, &[1.0, 2.0]), 3, 2),
            Err(PacketError::WrongFrame {
                expected: 3,
                got: 4
            })
        );
        assert_eq!(
            parse(&reply(3, 0.03, &[1.0]), 3, 2),
            Err(PacketError::WrongLength {
                expected: 32,
                got: 24
            })
        );
        assert_eq!(
            parse(&good[..good.len() - 1], 3, 2),
            Err(PacketError::Truncated {
                announced: 32,
                got: 31
            })
        );
        let mut long = good.clone();
        long.push(0);
        assert!(matches!(
            parse(&long, 3, 2),
            Err(PacketError::Truncated { got: 33, .. })
        ));
        let mut kind = good.clone();
        kind[1] = STEP_REQUEST;
        assert_eq!(
            parse(&kind, 3, 2),
            Err(PacketError::WrongKind { got: b's' })
        );
        assert_eq!(
            parse(b"this line is not JSON {\n", 3, 2),
            Err(PacketError::NotAFrame { got: b't' })
        );
        assert_eq!(parse(&good[..5], 3, 2), Err(PacketError::Short { got: 5 }));
        assert!(parse(&good, 3, 2).is_ok());
    }

    #[test]
    fn finds_the_end_of_frames_and_lines() {
        let frame = reply(1, 0.01, &[1.0]);
        for cut in 0..frame.len() {
            assert_eq!(message_end(&frame[..cut], 0), Ok(None), "{cut}");
        }
        assert_eq!(message_end(&frame, 0), Ok(Some(frame.len())));
        // A NUL or a newline inside a frame's payload does not end it.
        let nl = reply(u64::from(b'\n'), 0.0, &[0.0]);
        assert_eq!(message_end(&nl, 0), Ok(Some(nl.len())));
        let line = b"{\"op\":\"error\"}\nrest";
        assert_eq!(message_end(line, 0), Ok(Some(15)));
        assert_eq!(message_end(line, 5), Ok(Some(15)));
        assert_eq!(message_end(b"{\"op\"", 0), Ok(None));
        let mut huge = vec![FRAME_MARK, STEP_REPLY];
        huge.extend_from_slice(&u32::MAX.to_le_bytes());
        assert_eq!(
            message_end(&huge, 0),
            Err(FramingError::FrameTooLong {
                announced: u32::MAX as usize
            })
        );
        let long_line = vec![b'x'; MAX_LINE_BYTES + 1];
        assert_eq!(
            message_end(&long_line, 0),
            Err(FramingError::LineTooLong {
                got: MAX_LINE_BYTES + 1
            })
        );
    }

    /// Inputs per property test below: the proptest default (256) is too
    /// few for a parser; 4096 of each kind runs in well under a second.
    const FUZZ_CASES: u32 = 4096;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(FUZZ_CASES))]

        /// Any bytes: an error or a reply, never a panic; and whatever is
        /// accepted is a well-formed reply that reads back as written.
        #[test]
        fn never_panics_and_accepts_only_whole_replies(bytes in proptest::collection::vec(any::<u8>(), 0..80)) {
            let mut s = State::with_fields(2);
            if parse_step_reply(&bytes, 1, &mut s).is_ok() {
                prop_assert_eq!(&reply(s.k, s.t_s, &s.x), &bytes);
            }
            let _ = message_end(&bytes, 0);
        }

        /// A good reply with one byte changed is refused or reads the
        /// changed value: a flipped header byte or frame counter never
        /// passes unnoticed.
        #[test]
        fn a_changed_header_byte_is_refused(at in 0usize..14, to in any::<u8>(), x in proptest::collection::vec(-1e6f64..1e6, 1..8)) {
            let mut msg = reply(5, 0.05, &x);
            prop_assume!(msg[at] != to);
            msg[at] = to;
            prop_assert!(parse(&msg, 5, x.len()).is_err());
        }

        /// Binary frames are exact: every finite command and state value
        /// comes back bit for bit.
        #[test]
        fn round_trips_bit_for_bit(k in any::<u64>(), c in proptest::array::uniform4(any::<f64>().prop_filter("finite", |v| v.is_finite())), x in proptest::collection::vec(any::<f64>().prop_filter("not infinite", |v| !v.is_infinite()), 0..40)) {
            let mut buf = Vec::new();
            encode_step(&mut buf, k, &c).unwrap();
            prop_assert_eq!(message_end(&buf, 0), Ok(Some(buf.len())));
            let words: Vec<u64> = buf[HEADER_BYTES..].chunks_exact(8).map(|w| u64::from_le_bytes(w.try_into().unwrap())).collect();
            prop_assert_eq!(words[0], k);
            for (w, c) in words[1..].iter().zip(&c) {
                prop_assert_eq!(*w, c.to_bits());
            }
            let t_s = f64::from_bits(k >> 12); // any finite time
            let msg = reply(k, t_s, &x);
            let s = parse(&msg, k, x.len()).unwrap();
            prop_assert_eq!(s.t_s.to_bits(), t_s.to_bits());
            for (got, want) in s.x.iter().zip(&x) {
                prop_assert_eq!(got.to_bits(), want.to_bits());
            }
        }
    }
}
