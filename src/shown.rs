//! How text from outside (a name in a file, a line from the host) appears
//! in a message: control characters escaped and cut to a bounded length,
//! so a 10 MB name or a terminal escape sequence cannot flood or drive the
//! terminal. "Control" is Unicode's control characters and the invisible
//! ones that move or reorder what follows them ([`INVISIBLE`]): a right-to-
//! left override in a scenario name would otherwise print the rest of the
//! line backwards, and a line separator would start a line of its own.

/// The most characters of outside text a message shows.
pub const SHOWN_CHARS: usize = 80;

/// `text` escaped as Rust's `{:?}` does for control characters (without
/// quotes), cut to [`SHOWN_CHARS`] characters with `...` and the full
/// length in bytes when longer.
pub fn shown(text: &str) -> String {
    escaped_within(text, SHOWN_CHARS, |_| false)
}

/// `text` with its control characters escaped, whole: for what a command
/// prints as its result (a path the user copies), where a cut would lie.
pub fn escaped(text: &str) -> String {
    escaped_within(text, usize::MAX, |_| false)
}

/// The most characters of one line of an error message.
pub const MESSAGE_LINE_CHARS: usize = 2_000;

/// The longest run of digits an error message shows whole: Rust prints an
/// `f64` without an exponent, so a file's `1e300` would come back as 301
/// digits; 17 significant digits tell any two `f64` apart.
pub const MESSAGE_DIGIT_RUN: usize = 24;

/// An error message as the terminal gets it: control characters escaped
/// but for its line breaks, each line cut to [`MESSAGE_LINE_CHARS`], and a
/// run of more than [`MESSAGE_DIGIT_RUN`] digits shown as its first 17 and
/// its length. The library quotes outside text through [`shown`]; this is
/// the last guard for text quoted by others (a TOML parser's source line)
/// and for numbers from outside formatted whole.
pub fn message(text: &str) -> String {
    text.split('\n')
        .map(|line| short_digit_runs(&escaped_within(line, MESSAGE_LINE_CHARS, |c| c == '\t')))
        .collect::<Vec<_>>()
        .join("\n")
}

fn short_digit_runs(line: &str) -> String {
    let mut out = String::with_capacity(line.len());
    let mut rest = line;
    while let Some(start) = rest.find(|c: char| c.is_ascii_digit()) {
        out.push_str(&rest[..start]);
        let run = &rest[start..];
        let len = run.find(|c: char| !c.is_ascii_digit()).unwrap_or(run.len());
        if len > MESSAGE_DIGIT_RUN {
            out.push_str(&format!("{}...({len} digits)", &run[..17]));
        } else {
            out.push_str(&run[..len]);
        }
        rest = &run[len..];
    }
    out.push_str(rest);
    out
}

/// The invisible characters escaped besides Unicode's controls (category
/// Cc): the bidirectional marks, embeddings, overrides and isolates (the
/// "Trojan Source" characters, CVE-2021-42574), the line and paragraph
/// separators, the zero-width characters, the byte order mark and the
/// interlinear annotation marks.
pub const INVISIBLE: &[std::ops::RangeInclusive<char>] = &[
    '\u{61c}'..='\u{61c}',
    '\u{200b}'..='\u{200f}',
    '\u{2028}'..='\u{202e}',
    '\u{2060}'..='\u{2069}',
    '\u{feff}'..='\u{feff}',
    '\u{fff9}'..='\u{fffb}',
];

fn escaped_within(text: &str, max_chars: usize, kept: impl Fn(char) -> bool) -> String {
    let mut out = String::new();
    for (i, c) in text.chars().enumerate() {
        if i == max_chars {
            out.push_str(&format!("... ({} bytes)", text.len()));
            return out;
        }
        if kept(c) {
            out.push(c);
        } else if c.is_control() {
            out.extend(c.escape_debug());
        } else if INVISIBLE.iter().any(|r| r.contains(&c)) {
            out.extend(c.escape_unicode());
        } else {
            out.push(c);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_control_characters_and_cuts_long_text() {
        assert_eq!(shown("paper-10mph"), "paper-10mph");
        assert_eq!(shown("a\u{1b}[2Jb\n"), "a\\u{1b}[2Jb\\n");
        let long = "x".repeat(10_000_000);
        let s = shown(&long);
        assert!(s.starts_with(&"x".repeat(SHOWN_CHARS)));
        assert!(s.ends_with("... (10000000 bytes)"), "{s}");
        assert!(s.len() < SHOWN_CHARS + 30);
        assert_eq!(escaped(&long), long);
        assert_eq!(escaped("a\u{7}b"), "a\\u{7}b");
    }

    #[test]
    fn a_message_shows_a_long_run_of_digits_by_its_length() {
        let huge = format!("{}", 1e300_f64);
        assert_eq!(huge.len(), 301);
        let m = message(&format!("`run.duration_s`: {huge} s at 1000 Hz"));
        assert_eq!(
            m,
            "`run.duration_s`: 10000000000000000...(301 digits) s at 1000 Hz"
        );
        // Ordinary numbers, times and ids are left whole.
        let plain = "frame 36000000 at 20261224T233959Z, 0.30000000000000004 rad";
        assert_eq!(message(plain), plain);
        let edge = "1".repeat(MESSAGE_DIGIT_RUN);
        assert_eq!(message(&edge), edge);
    }

    #[test]
    fn escapes_the_invisible_characters_that_reorder_a_line() {
        // A right-to-left override, a line separator, a zero-width space,
        // a byte order mark, a first-strong isolate: each as \u{..}.
        assert_eq!(shown("a\u{202e}b"), "a\\u{202e}b");
        assert_eq!(escaped("a\u{2028}b"), "a\\u{2028}b");
        assert_eq!(
            shown("\u{200b}\u{feff}\u{2068}"),
            "\\u{200b}\\u{feff}\\u{2068}"
        );
        assert_eq!(message("x\u{202d}y\nz"), "x\\u{202d}y\nz");
        // Visible non-ASCII text is kept as it is.
        assert_eq!(shown("Überflug-γ-ヘリ"), "Überflug-γ-ヘリ");
        for range in INVISIBLE {
            for c in range.clone() {
                assert!(shown(&c.to_string()).starts_with("\\u{"), "{:x}", c as u32);
            }
        }
    }

    #[test]
    fn a_message_keeps_its_lines_and_cuts_each() {
        let m = message("line one\n\tat \u{1b}[2J\r\n");
        assert_eq!(m, "line one\n\tat \\u{1b}[2J\\r\n");
        let long = format!("head\n{}\ntail", "y".repeat(5_000_000));
        let m = message(&long);
        assert!(m.starts_with("head\n"), "{}", &m[..20]);
        assert!(m.ends_with("... (5000000 bytes)\ntail"));
        assert!(m.len() < MESSAGE_LINE_CHARS + 40);
    }
}
