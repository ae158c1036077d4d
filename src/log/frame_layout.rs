//! A frame channel's message layout, learned from the last message the
//! byte scanner (`frame_scan`) accepted: the text between its values
//! (`{"k":`, `,"t_s":`, `,"x_err":{"u":`, ...) and what each value is. The
//! writer gives every message of a channel the same keys in the same order,
//! so the next message is decoded by comparing that text byte for byte and
//! reading only the values between — no key is scanned, looked up or
//! hashed. A message that differs anywhere (another key, order or spacing,
//! a field added by a newer schema) does not match and goes to the scanner,
//! whose layout is then learned in turn.
//!
//! A match decodes exactly as the scanner would: the text compared is the
//! grammar's own tokens between those values (whitespace, `,`, `:`, braces
//! and keys, whose slots depend on the key alone), and the values are read
//! by the scanner's own functions, so the scanner would take the same path
//! through the message and fill the same slots — all of them, since the
//! message learned from filled them all.

use super::frame_decode::Decoded;
use super::frame_scan::Scanner;

/// What a value of a message is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Slot {
    K,
    TimeS,
    /// The value of field `i` (a number or `null`).
    Number(usize),
    /// Flag `i` (a bool).
    Flag(usize),
    /// An unknown key's scalar value.
    Skip,
}

/// Where a value of a message was, and what it is.
#[derive(Debug, Clone, Copy)]
pub(super) struct Span {
    pub start: usize,
    pub end: usize,
    pub slot: Slot,
}

/// The layout of the message last learned (none at first).
#[derive(Debug, Default)]
pub(super) struct Layout {
    /// The text around the values, concatenated.
    text: Vec<u8>,
    /// Per value: where the text before it ends in `text`, and its slot.
    steps: Vec<(usize, Slot)>,
    learned: bool,
}

impl Layout {
    /// Learns the layout of `bytes`, a message whose values the scanner
    /// read at `spans` (in order, within `bytes`).
    pub fn learn(&mut self, bytes: &[u8], spans: &[Span]) {
        self.text.clear();
        self.steps.clear();
        let mut at = 0;
        for span in spans {
            self.text.extend_from_slice(&bytes[at..span.start]);
            self.steps.push((self.text.len(), span.slot));
            at = span.end;
        }
        self.text.extend_from_slice(&bytes[at..]);
        self.learned = true;
    }

    /// Decodes `bytes` into `out` if it has the learned layout, as the
    /// scanner would (`convert` as there); None if it has not.
    pub fn decode(&self, bytes: &[u8], out: &mut Decoded, convert: &[bool]) -> Option<(u64, f64)> {
        if !self.learned {
            return None;
        }
        let (mut k, mut t_s) = (None, None);
        let mut s = Scanner::at(bytes, 0);
        let mut from = 0;
        for &(to, slot) in &self.steps {
            let piece = &self.text[from..to];
            if !bytes
                .get(s.i..)
                .is_some_and(|rest| starts_with(rest, piece))
            {
                return None;
            }
            s.i += piece.len();
            from = to;
            match slot {
                Slot::K => k = Some(s.unsigned()?),
                Slot::TimeS => t_s = Some(s.number_or_null(true)?),
                Slot::Number(i) => *out.values.get_mut(i)? = s.number_or_null(*convert.get(i)?)?,
                Slot::Flag(i) => *out.flags.get_mut(i)? = s.boolean()?,
                Slot::Skip => s.skip_scalar()?,
            }
        }
        let last = &self.text[from..];
        if !bytes
            .get(s.i..)
            .is_some_and(|rest| rest.len() == last.len() && starts_with(rest, last))
        {
            return None;
        }
        Some((k?, t_s?))
    }
}

/// Whether `bytes` starts with `piece`, eight bytes at a time: the pieces
/// between a message's values are a few bytes to a few tens, too short for
/// the library `memcmp` call of a slice comparison to pay (it was 7 % of
/// a replay's decoding thread).
fn starts_with(bytes: &[u8], piece: &[u8]) -> bool {
    let Some(head) = bytes.get(..piece.len()) else {
        return false;
    };
    let (words, tail) = head.as_chunks::<8>();
    let (piece_words, piece_tail) = piece.as_chunks::<8>();
    words
        .iter()
        .zip(piece_words)
        .all(|(a, b)| u64::from_ne_bytes(*a) == u64::from_ne_bytes(*b))
        && tail.iter().zip(piece_tail).all(|(a, b)| a == b)
}
