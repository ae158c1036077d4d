//! Decoding a frame message's JSON straight into its channel's next column
//! values, without building a JSON tree: the reader's hot path, since a
//! 60 s run at 1 kHz is 240,000 frame messages, and a `serde_json::Value`
//! tree per message costs about twice this decoder's time
//! (`tests/replay_bench.rs`; figures in the README).
//!
//! A [`FrameShape`] knows where every number of a channel's messages goes
//! (a top-level field or one inside a named object) and, for
//! `/actuators`, where its `saturated` flags go; [`FrameShape::decode`]
//! fills a reused [`Decoded`]. Unknown keys are skipped, as a JSON object
//! reader would; a missing field or a value of the wrong type is an error
//! naming it. Keys are looked up by [`Lookup`], which first tries the key
//! that followed the previous one last time: the writer always writes the
//! same order, so hashing (12 % of the reader's time in a profile) is rarely needed.
//!
//! Three decoders, fastest first: the channel's learned layout
//! (`frame_layout`), which compares the text between the values; the byte
//! scanner (`frame_scan`), whose layout is then learned; and serde, for
//! everything the scanner does not accept.

use super::frame_layout::{Layout, Span};
use serde::de::{self, DeserializeSeed, Deserializer, IgnoredAny, MapAccess, Visitor};
use std::cell::Cell;
use std::collections::HashMap;
use std::fmt;

/// A value's place in a message: an optional enclosing object, then a key.
pub(crate) struct Key {
    pub group: Option<&'static str>,
    pub key: String,
}

impl Key {
    /// The column name: `group.key` or `key`.
    pub fn column_name(&self) -> String {
        match self.group {
            Some(g) => format!("{g}.{}", self.key),
            None => self.key.clone(),
        }
    }
}

/// What a top-level key of a message holds.
#[derive(Clone, Copy)]
pub(super) enum Top {
    K,
    TimeS,
    Number(usize),
    Group(usize),
    Flags,
}

/// Key → value, trying the entry after the last hit before hashing.
pub(super) struct Lookup<T> {
    entries: Vec<(String, T)>,
    index: HashMap<String, usize>,
    next: Cell<usize>,
}

impl<T: Copy> Lookup<T> {
    fn new(entries: Vec<(String, T)>) -> Self {
        let index = entries
            .iter()
            .enumerate()
            .map(|(i, (k, _))| (k.clone(), i))
            .collect();
        Lookup {
            entries,
            index,
            next: Cell::new(0),
        }
    }

    pub(super) fn get(&self, key: &str) -> Option<T> {
        let guess = self.next.get();
        let i = match self.entries.get(guess) {
            Some((k, _)) if k == key => guess,
            _ => *self.index.get(key)?,
        };
        // After the last key the next message's first is guessed.
        self.next.set(if i + 1 == self.entries.len() {
            0
        } else {
            i + 1
        });
        Some(self.entries[i].1)
    }
}

/// Where each field of a frame channel's messages goes.
pub(crate) struct FrameShape {
    keys: Vec<Key>,
    pub(super) top: Lookup<Top>,
    /// Per group: key → value slot.
    pub(super) groups: Vec<Lookup<usize>>,
    /// Flag object's name and key → flag slot.
    pub(super) flags: Option<(&'static str, Vec<String>, Lookup<usize>)>,
    /// The layout of the last message the scanner accepted.
    layout: Layout,
    /// The values the scanner read, reused.
    spans: Vec<Span>,
}

/// One decoded message; reused from message to message.
#[derive(Default)]
pub(crate) struct Decoded {
    k: Option<u64>,
    t_s: Option<f64>,
    /// One per [`Key`], NaN for `null`.
    pub values: Vec<f64>,
    pub(super) seen: Vec<bool>,
    pub flags: Vec<bool>,
    pub(super) flag_seen: Vec<bool>,
}

impl Decoded {
    /// Empty slots for one message of `shape`.
    pub(super) fn reset(&mut self, shape: &FrameShape) {
        let n_flags = shape.flags.as_ref().map_or(0, |f| f.1.len());
        self.k = None;
        self.t_s = None;
        self.values.clear();
        self.values.resize(shape.keys.len(), f64::NAN);
        self.seen.clear();
        self.seen.resize(shape.keys.len(), false);
        self.flags.clear();
        self.flags.resize(n_flags, false);
        self.flag_seen.clear();
        self.flag_seen.resize(n_flags, false);
    }
}

impl FrameShape {
    /// Numbers at `keys` (column order); with `flags`, an object of that
    /// name holding one bool per listed key.
    pub fn new(keys: Vec<Key>, flags: Option<(&'static str, Vec<String>)>) -> Self {
        let mut top = vec![("k".to_string(), Top::K), ("t_s".to_string(), Top::TimeS)];
        let mut groups: Vec<Vec<(String, usize)>> = Vec::new();
        let mut group_names: Vec<&'static str> = Vec::new();
        for (slot, key) in keys.iter().enumerate() {
            match key.group {
                None => top.push((key.key.clone(), Top::Number(slot))),
                Some(g) => {
                    let gi = group_names.iter().position(|n| *n == g).unwrap_or_else(|| {
                        group_names.push(g);
                        groups.push(Vec::new());
                        top.push((g.to_string(), Top::Group(groups.len() - 1)));
                        groups.len() - 1
                    });
                    groups[gi].push((key.key.clone(), slot));
                }
            }
        }
        let flags = flags.map(|(name, list)| {
            top.push((name.to_string(), Top::Flags));
            let map = list
                .iter()
                .enumerate()
                .map(|(i, k)| (k.clone(), i))
                .collect();
            (name, list, Lookup::new(map))
        });
        FrameShape {
            keys,
            top: Lookup::new(top),
            groups: groups.into_iter().map(Lookup::new).collect(),
            flags,
            layout: Layout::default(),
            spans: Vec::new(),
        }
    }

    pub fn column_names(&self) -> Vec<String> {
        self.keys.iter().map(Key::column_name).collect()
    }

    /// The number of fields (of [`Decoded::values`]).
    pub fn field_count(&self) -> usize {
        self.keys.len()
    }

    /// Decodes one message into `out` and returns its `k` and `t_s`; the
    /// error describes what is wrong. The learned layout or the byte
    /// scanner decode the writer's messages (see the module doc); what they
    /// leave goes through serde. Field `i` whose `convert[i]` is false may
    /// be left NaN (checked, not converted); `convert` has one entry per
    /// field.
    pub fn decode(
        &mut self,
        bytes: &[u8],
        out: &mut Decoded,
        convert: &[bool],
    ) -> Result<(u64, f64), String> {
        out.reset(self);
        if let Some(frame) = self.layout.decode(bytes, out, convert) {
            return Ok(frame);
        }
        out.reset(self);
        let mut spans = std::mem::take(&mut self.spans);
        let scanned = super::frame_scan::scan(self, bytes, out, convert, &mut spans);
        if scanned.is_some() {
            self.layout.learn(bytes, &spans);
        }
        self.spans = spans;
        match scanned {
            Some(frame) => Ok(frame),
            None => self.decode_with_serde(bytes, out),
        }
    }

    /// [`FrameShape::decode`] through serde alone.
    pub(super) fn decode_with_serde(
        &self,
        bytes: &[u8],
        out: &mut Decoded,
    ) -> Result<(u64, f64), String> {
        out.reset(self);
        // One UTF-8 check of the whole message is cheaper than serde_json's
        // check of every key.
        let text = std::str::from_utf8(bytes).map_err(|e| format!("not UTF-8: {e}"))?;
        let mut de = serde_json::Deserializer::from_str(text);
        MessageSeed { shape: self, out }
            .deserialize(&mut de)
            .and_then(|()| de.end())
            .map_err(|e| e.to_string())?;
        let k = out.k.ok_or("no integer field `k`")?;
        let t_s = out.t_s.ok_or("no field `t_s`")?;
        if let Some(i) = out.seen.iter().position(|s| !s) {
            return Err(format!("no field `{}`", self.keys[i].column_name()));
        }
        if let (Some((name, list, _)), Some(i)) =
            (&self.flags, out.flag_seen.iter().position(|s| !s))
        {
            return Err(format!("no field `{name}.{}`", list[i]));
        }
        Ok((k, t_s))
    }
}

/// Looks a key up without allocating it.
struct KeySeed<'a, T>(&'a Lookup<T>);

impl<'de, T: Copy> DeserializeSeed<'de> for KeySeed<'_, T> {
    type Value = Option<T>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Option<T>, D::Error> {
        d.deserialize_str(self)
    }
}

impl<'de, T: Copy> Visitor<'de> for KeySeed<'_, T> {
    type Value = Option<T>;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a field name")
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<Option<T>, E> {
        Ok(self.0.get(v))
    }
}

/// A number, or `null` read as NaN.
#[derive(Clone, Copy)]
struct Number;

impl<'de> DeserializeSeed<'de> for Number {
    type Value = f64;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<f64, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for Number {
    type Value = f64;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number or null")
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<f64, E> {
        Ok(v)
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<f64, E> {
        Ok(v as f64)
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<f64, E> {
        Ok(v as f64)
    }
    fn visit_unit<E: de::Error>(self) -> Result<f64, E> {
        Ok(f64::NAN)
    }
}

/// The top-level object.
struct MessageSeed<'a> {
    shape: &'a FrameShape,
    out: &'a mut Decoded,
}

impl<'de> DeserializeSeed<'de> for MessageSeed<'_> {
    type Value = ();
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for MessageSeed<'_> {
    type Value = ();
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a frame message (a JSON object)")
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        let out = self.out;
        while let Some(top) = map.next_key_seed(KeySeed(&self.shape.top))? {
            match top {
                Some(Top::K) => out.k = Some(map.next_value::<u64>()?),
                Some(Top::TimeS) => out.t_s = Some(map.next_value_seed(Number)?),
                Some(Top::Number(i)) => {
                    out.values[i] = map.next_value_seed(Number)?;
                    out.seen[i] = true;
                }
                Some(Top::Group(g)) => map.next_value_seed(Object {
                    keys: &self.shape.groups[g],
                    values: &mut out.values,
                    seen: &mut out.seen,
                    value: Number,
                })?,
                Some(Top::Flags) => {
                    let keys = &self
                        .shape
                        .flags
                        .as_ref()
                        .expect("Top::Flags only with flags")
                        .2;
                    map.next_value_seed(Object {
                        keys,
                        values: &mut out.flags,
                        seen: &mut out.flag_seen,
                        value: Bool,
                    })?
                }
                None => {
                    map.next_value::<IgnoredAny>()?;
                }
            }
        }
        Ok(())
    }
}

/// A bool.
#[derive(Clone, Copy)]
struct Bool;

impl<'de> DeserializeSeed<'de> for Bool {
    type Value = bool;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<bool, D::Error> {
        serde::Deserialize::deserialize(d)
    }
}

/// A nested object whose known keys hold values read by `value`.
struct Object<'a, S, V> {
    keys: &'a Lookup<usize>,
    values: &'a mut [V],
    seen: &'a mut [bool],
    value: S,
}

impl<'de, S, V> DeserializeSeed<'de> for Object<'_, S, V>
where
    S: Copy + for<'x> DeserializeSeed<'x, Value = V>,
{
    type Value = ();
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de, S, V> Visitor<'de> for Object<'_, S, V>
where
    S: Copy + for<'x> DeserializeSeed<'x, Value = V>,
{
    type Value = ();
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("an object")
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        while let Some(slot) = map.next_key_seed(KeySeed(self.keys))? {
            match slot {
                Some(i) => {
                    self.values[i] = map.next_value_seed(self.value)?;
                    self.seen[i] = true;
                }
                None => {
                    map.next_value::<IgnoredAny>()?;
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every field of [`shape`] converted.
    const ALL: [bool; 3] = [true; 3];

    fn shape() -> FrameShape {
        let key = |group, key: &str| Key {
            group,
            key: key.into(),
        };
        FrameShape::new(
            vec![
                key(None, "a_mps"),
                key(Some("x"), "u_mps"),
                key(Some("x"), "q_radps"),
            ],
            Some(("saturated", vec!["a_mps".into()])),
        )
    }

    #[test]
    fn decodes_in_any_key_order_and_skips_unknown_keys() {
        let mut s = shape();
        let mut d = Decoded::default();
        let msg = br#"{"k":3,"t_s":0.5,"a_mps":1.5,"x":{"u_mps":null,"q_radps":-2},"saturated":{"a_mps":true}}"#;
        assert_eq!(s.decode(msg, &mut d, &ALL).unwrap(), (3, 0.5));
        assert_eq!(d.values[0], 1.5);
        assert!(d.values[1].is_nan());
        assert_eq!(d.values[2], -2.0);
        assert_eq!(d.flags, [true]);
        // Reordered, with extra keys: the guess misses, the index finds it.
        let msg = br#"{"extra":{"deep":[1,{"k":2}]},"x":{"q_radps":4,"zz":1,"u_mps":5},"saturated":{"a_mps":false},"a_mps":0,"t_s":1,"k":9}"#;
        assert_eq!(s.decode(msg, &mut d, &ALL).unwrap(), (9, 1.0));
        assert_eq!(d.values, [0.0, 5.0, 4.0]);
        assert_eq!(d.flags, [false]);
    }

    #[test]
    fn missing_and_mistyped_fields_are_named() {
        let mut s = shape();
        let mut d = Decoded::default();
        let cases: [(&[u8], &str); 6] = [
            (br#"{"t_s":0,"a_mps":1,"x":{"u_mps":1,"q_radps":1},"saturated":{"a_mps":true}}"#, "`k`"),
            (br#"{"k":0,"a_mps":1,"x":{"u_mps":1,"q_radps":1},"saturated":{"a_mps":true}}"#, "`t_s`"),
            (br#"{"k":0,"t_s":0,"a_mps":1,"x":{"u_mps":1},"saturated":{"a_mps":true}}"#, "`x.q_radps`"),
            (br#"{"k":0,"t_s":0,"a_mps":1,"x":{"u_mps":1,"q_radps":1}}"#, "`saturated.a_mps`"),
            (br#"{"k":0,"t_s":0,"a_mps":"1","x":{"u_mps":1,"q_radps":1},"saturated":{"a_mps":true}}"#, "a number or null"),
            (br#"{"k":0,"t_s":0,"a_mps":1,"x":[1,2],"saturated":{"a_mps":true}}"#, "an object"),
        ];
        for (msg, want) in cases {
            let e = s.decode(msg, &mut d, &ALL).unwrap_err();
            assert!(e.contains(want), "{}: {e}", String::from_utf8_lossy(msg));
        }
        assert!(s.decode(b"{} trailing", &mut d, &ALL).is_err());
        assert!(s.decode(b"[1]", &mut d, &ALL).is_err());
    }
}
