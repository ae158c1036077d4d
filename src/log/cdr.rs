//! The CDR encoding of the frame channels (log schema 2, specified in
//! [`super::schema`], "Encodings"): the message bytes the writer appends,
//! their decoding in the reader, and the `ros2msg` text of each channel's
//! schema, all from one description of a channel's fields
//! ([`ChannelFields`], `schema::frame_fields`).
//!
//! A frame message is positional: a 4-byte encapsulation header, `k`,
//! `t_s`, every number in the channel's column order, then the flags.
//! Every number is a `float64` at an offset that is a multiple of 8 from
//! the header's end, so CDR's alignment rule needs no padding, and a
//! message of a given channel always has the same length. Decoding is
//! then a length check and fixed-offset reads: that is why this encoding
//! exists, since the JSON of the same frame costs the reader several
//! times more to parse (`heli bench replay`).

use super::frame_decode::{Decoded, FrameShape, Key};
use super::schema::ChannelFields;

/// The encapsulation header of plain little-endian CDR (`CDR_LE`, options
/// 0): the first four bytes of every message.
pub(crate) const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Bytes before the first value: the header, `k` and `t_s`.
const PREFIX_BYTES: usize = CDR_LE_HEADER.len() + 16;

/// Appends the message of one frame to `out` (cleared first). A
/// non-finite number is written as NaN, as the JSON encoding's `null`
/// reads back, so both encodings of a run read back the same.
pub(crate) fn encode_frame(out: &mut Vec<u8>, k: u64, t_s: f64, nums: &[f64], bools: &[bool]) {
    out.clear();
    out.extend_from_slice(&CDR_LE_HEADER);
    out.extend_from_slice(&k.to_le_bytes());
    out.extend_from_slice(&finite_or_nan(t_s).to_le_bytes());
    for x in nums {
        out.extend_from_slice(&finite_or_nan(*x).to_le_bytes());
    }
    out.extend(bools.iter().map(|b| u8::from(*b)));
}

fn finite_or_nan(x: f64) -> f64 {
    if x.is_finite() {
        x
    } else {
        f64::NAN
    }
}

/// Decodes one message of `shape`'s channel into `out` and returns its
/// `k` and `t_s`; the error says what is wrong. Nothing of the bytes is
/// trusted: the length must be the channel's exactly, the header plain
/// little-endian CDR and every flag byte 0 or 1.
pub(crate) fn decode_frame(
    shape: &FrameShape,
    bytes: &[u8],
    out: &mut Decoded,
) -> Result<(u64, f64), String> {
    out.reset(shape);
    let n_values = out.values.len();
    let n_flags = out.flags.len();
    let expected = PREFIX_BYTES + 8 * n_values + n_flags;
    if bytes.len() != expected {
        return Err(format!(
            "a CDR message of {} bytes, where this channel's are {expected} bytes \
             ({n_values} numbers and {n_flags} flags)",
            bytes.len()
        ));
    }
    let (header, body) = bytes.split_at(CDR_LE_HEADER.len());
    if header != CDR_LE_HEADER {
        return Err(format!(
            "encapsulation header {header:02x?}, where plain little-endian CDR is {CDR_LE_HEADER:02x?}"
        ));
    }
    let (words, flags) = body.split_at(8 * (2 + n_values));
    let mut words = words
        .chunks_exact(8)
        .map(|w| <[u8; 8]>::try_from(w).map_or(0, u64::from_le_bytes));
    // The length check above guarantees both words.
    let k = words.next().ok_or("no `k`")?;
    let t_s = finite_or_nan(f64::from_bits(words.next().ok_or("no `t_s`")?));
    for (v, w) in out.values.iter_mut().zip(words) {
        *v = finite_or_nan(f64::from_bits(w));
    }
    for (i, (f, byte)) in out.flags.iter_mut().zip(flags).enumerate() {
        *f = match byte {
            0 => false,
            1 => true,
            b => return Err(format!("flag {i} is the byte {b}, not 0 or 1")),
        };
    }
    Ok((k, t_s))
}

/// The line that separates a `ros2msg` schema's message definitions.
const SEPARATOR: &str =
    "================================================================================";

/// The package of every type this encoding defines.
const PACKAGE: &str = "heli_msgs";

/// `x_err` → `XErr`: a group's type name within its channel's type.
fn camel(name: &str) -> String {
    name.split('_')
        .filter(|p| !p.is_empty())
        .map(|p| {
            let mut c = p.chars();
            c.next().map_or(String::new(), |first| {
                first.to_ascii_uppercase().to_string() + c.as_str()
            })
        })
        .collect()
}

/// One field line: type, name and, when known, its unit as a comment.
fn field_line(ty: &str, name: &str, unit: Option<&str>) -> String {
    match unit {
        Some(u) => format!("{ty} {name}  # [{u}]\n"),
        None => format!("{ty} {name}\n"),
    }
}

/// The `ros2msg` schema text of a frame channel whose type is
/// `heli_msgs/msg/<type_name>` (the schema record's name): the channel's
/// definition, then one `MSG: heli_msgs/<type_name><Group>` definition per
/// group, in the message's order. `description` heads the definition as a
/// comment; `unit(key)` is a number's unit symbol, when it has one.
pub(crate) fn ros2msg(
    type_name: &str,
    description: &str,
    fields: &ChannelFields,
    unit: impl Fn(&Key) -> Option<String>,
) -> String {
    let number = |key: &Key| field_line("float64", &key.key, unit(key).as_deref());
    let mut main = format!("# {description}\n");
    main += &field_line("uint64", "k", None);
    main += &field_line("float64", "t_s", Some("s"));
    for key in fields.numbers.iter().filter(|k| k.group.is_none()) {
        main += &number(key);
    }
    let groups = fields.groups.iter().map(|g| {
        let members = fields.numbers.iter().filter(|k| k.group == Some(*g));
        (*g, members.map(number).collect::<String>())
    });
    let flags = fields.flags.iter().map(|(g, names)| {
        (
            *g,
            names.iter().map(|n| field_line("bool", n, None)).collect(),
        )
    });
    let mut nested = String::new();
    // An empty group is left out: ROS 2 has no empty message.
    for (g, text) in groups.chain(flags).filter(|(_, text)| !text.is_empty()) {
        let ty = format!("{PACKAGE}/{type_name}{}", camel(g));
        main += &format!("{ty} {g}\n");
        nested += &format!("{SEPARATOR}\nMSG: {ty}\n{text}");
    }
    main + &nested
}

/// What keeps `name` from being a field of a `ros2msg` schema, or None:
/// ROS 2's rule for field names, which Foxglove's parser and the `mcap`
/// libraries' ROS 2 decoders enforce: a lowercase ASCII letter, then
/// lowercase letters, digits and single `_`s, not ending in `_`.
pub(crate) fn field_name_problem(name: &str) -> Option<&'static str> {
    let bytes = name.as_bytes();
    if !bytes.first().is_some_and(u8::is_ascii_lowercase) {
        return Some("a ROS 2 field name starts with a lowercase letter");
    }
    if !bytes
        .iter()
        .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || *b == b'_')
    {
        return Some("a ROS 2 field name has only lowercase letters, digits and `_`");
    }
    if name.contains("__") || name.ends_with('_') {
        return Some("a ROS 2 field name has no `__` and does not end in `_`");
    }
    None
}

/// The schema record's name of a channel type: `heli_msgs/msg/<type_name>`.
pub(crate) fn schema_name(type_name: &str) -> String {
    format!("{PACKAGE}/msg/{type_name}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn key(group: Option<&'static str>, name: &str) -> Key {
        Key {
            group,
            key: name.to_string(),
        }
    }

    fn actuators() -> (Vec<Key>, Vec<String>) {
        let names = vec!["delta_coll_rad".to_string(), "delta_lon_rad".to_string()];
        (names.iter().map(|n| key(None, n)).collect(), names.clone())
    }

    fn shape_of(numbers: &[Key], flags: Option<(&'static str, &[String])>) -> FrameShape {
        let keys = numbers
            .iter()
            .map(|k| key(k.group, &k.key))
            .collect::<Vec<_>>();
        FrameShape::new(keys, flags.map(|(g, f)| (g, f.to_vec())))
    }

    #[test]
    fn a_frame_reads_back_bit_for_bit_with_non_finite_as_nan() {
        let (numbers, flags) = actuators();
        let shape = shape_of(&numbers, Some(("saturated", &flags)));
        let mut bytes = Vec::new();
        encode_frame(&mut bytes, 7, 0.007, &[-0.0, f64::INFINITY], &[true, false]);
        assert_eq!(bytes.len(), PREFIX_BYTES + 2 * 8 + 2);
        let mut out = Decoded::default();
        let (k, t_s) = decode_frame(&shape, &bytes, &mut out).unwrap();
        assert_eq!((k, t_s.to_bits()), (7, 0.007f64.to_bits()));
        assert_eq!(out.values[0].to_bits(), (-0.0f64).to_bits());
        assert!(out.values[1].is_nan());
        assert_eq!(out.flags, [true, false]);
    }

    #[test]
    fn damage_is_an_error_that_says_what() {
        let (numbers, flags) = actuators();
        let shape = shape_of(&numbers, Some(("saturated", &flags)));
        let mut good = Vec::new();
        encode_frame(&mut good, 1, 0.001, &[1.0, 2.0], &[false, true]);
        let mut out = Decoded::default();
        let short = decode_frame(&shape, &good[..good.len() - 1], &mut out).unwrap_err();
        assert!(
            short.contains("37 bytes") && short.contains("38"),
            "{short}"
        );
        let mut big_endian = good.clone();
        big_endian[1] = 0x00;
        let e = decode_frame(&shape, &big_endian, &mut out).unwrap_err();
        assert!(e.contains("encapsulation header"), "{e}");
        let mut flag = good.clone();
        *flag.last_mut().unwrap() = 2;
        let e = decode_frame(&shape, &flag, &mut out).unwrap_err();
        assert!(e.contains("flag 1 is the byte 2"), "{e}");
    }

    #[test]
    fn the_schema_names_groups_in_message_order_with_units() {
        let numbers = vec![
            key(None, "airspeed_mps"),
            key(Some("x_err"), "u"),
            key(Some("x_err"), "theta"),
            key(Some("gains"), "k_delta_coll_u"),
        ];
        let fields = ChannelFields {
            numbers,
            groups: vec!["x_err", "gains"],
            flags: None,
        };
        let text = ros2msg("Controller", "The law's view.", &fields, |k| {
            (k.key != "k_delta_coll_u").then(|| "m/s".to_string())
        });
        let expected = format!(
            "# The law's view.\nuint64 k\nfloat64 t_s  # [s]\nfloat64 airspeed_mps  # [m/s]\n\
             heli_msgs/ControllerXErr x_err\nheli_msgs/ControllerGains gains\n\
             {SEPARATOR}\nMSG: heli_msgs/ControllerXErr\nfloat64 u  # [m/s]\nfloat64 theta  # [m/s]\n\
             {SEPARATOR}\nMSG: heli_msgs/ControllerGains\nfloat64 k_delta_coll_u\n"
        );
        assert_eq!(text, expected);
        assert_eq!(schema_name("Controller"), "heli_msgs/msg/Controller");
    }

    #[test]
    fn field_names_follow_ros2s_rule() {
        for good in ["u_mps", "a1_rad", "k_delta_coll_int_u", "x", "theta"] {
            assert_eq!(field_name_problem(good), None, "{good}");
        }
        for bad in ["Vx_mps", "_u", "u__x", "u_", "1u", "", "u-x"] {
            assert!(field_name_problem(bad).is_some(), "{bad}");
        }
    }

    #[test]
    fn an_empty_flag_group_is_left_out() {
        let fields = ChannelFields {
            numbers: vec![],
            groups: vec![],
            flags: Some(("saturated", vec![])),
        };
        let text = ros2msg("Actuators", "none", &fields, |_| None);
        assert_eq!(text, "# none\nuint64 k\nfloat64 t_s  # [s]\n");
    }

    proptest! {
        /// Any bytes at all decode or fail with a message; none panics.
        #[test]
        fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..80)) {
            let (numbers, flags) = actuators();
            let shape = shape_of(&numbers, Some(("saturated", &flags)));
            let mut out = Decoded::default();
            let _ = decode_frame(&shape, &bytes, &mut out);
        }
    }
}
