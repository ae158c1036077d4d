//! How text from outside (a name in a file, a line from the host) appears
//! in a message: control characters escaped and cut to a bounded length,
//! so a 10 MB name or a terminal escape sequence cannot flood or drive the
//! terminal.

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

/// An error message as the terminal gets it: control characters escaped
/// but for its line breaks, each line cut to [`MESSAGE_LINE_CHARS`]. The
/// library quotes outside text through [`shown`]; this is the last guard
/// for text quoted by others (a TOML parser's source line).
pub fn message(text: &str) -> String {
    text.split('\n')
        .map(|line| escaped_within(line, MESSAGE_LINE_CHARS, |c| c == '\t'))
        .collect::<Vec<_>>()
        .join("\n")
}

fn escaped_within(text: &str, max_chars: usize, kept: impl Fn(char) -> bool) -> String {
    let mut out = String::new();
    for (i, c) in text.chars().enumerate() {
        if i == max_chars {
            out.push_str(&format!("... ({} bytes)", text.len()));
            return out;
        }
        if c.is_control() && !kept(c) {
            out.extend(c.escape_debug());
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
