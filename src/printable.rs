//! Text taken from files, made safe to print on a terminal.
//!
//! Names, units and header text that readers quote come from the bytes of
//! a file, which may hold anything: an escape sequence (`ESC [ 2 J` clears
//! the screen, `ESC ] 0 ;` retitles the window, others have rewritten the
//! lines above or written to files through old terminals), a carriage
//! return that overprints what came before it, a newline that breaks the
//! one-line error a script parses, or a Unicode control that reorders the
//! text around it. [`escaped`] writes each such character as an escape:
//! `\x1b` for the ASCII controls and DEL, `\u{9b}` for the others. Every
//! other character, including the letters of every script, is kept.

use std::borrow::Cow;
use std::fmt::Write;

/// True for a character that must not reach a terminal raw: the control
/// characters (Unicode's Cc: C0, DEL and C1), the line and paragraph
/// separators, and the controls of bidirectional text, which reorder what
/// is shown around them.
pub fn is_unsafe(c: char) -> bool {
    c.is_control()
        || matches!(c, '\u{2028}' | '\u{2029}' | '\u{061c}' | '\u{200e}' | '\u{200f}')
        || ('\u{202a}'..='\u{202e}').contains(&c)
        || ('\u{2066}'..='\u{2069}').contains(&c)
}

/// `text` with every character that [`is_unsafe`] escaped (`\x1b`,
/// `\u{202e}`); borrowed when there is none.
pub fn escaped(text: &str) -> Cow<'_, str> {
    if !text.chars().any(is_unsafe) {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        if !is_unsafe(c) {
            out.push(c);
        } else if (c as u32) < 0x80 {
            let _ = write!(out, "\\x{:02x}", c as u32);
        } else {
            let _ = write!(out, "\\u{{{:x}}}", c as u32);
        }
    }
    Cow::Owned(out)
}

/// Escapes `text` in place (see [`escaped`]).
pub fn escape_in_place(text: &mut String) {
    if let Cow::Owned(safe) = escaped(text) {
        *text = safe;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn controls_are_escaped_and_every_other_character_kept() {
        assert!(matches!(escaped("Höhe µm 高さ"), Cow::Borrowed("Höhe µm 高さ")));
        assert_eq!(escaped("\x1b[2Jred\x07"), "\\x1b[2Jred\\x07");
        assert_eq!(escaped("a\nb\rc\td\x7f"), "a\\x0ab\\x0dc\\x09d\\x7f");
        assert_eq!(escaped("\u{9b}31m"), "\\u{9b}31m");
        assert_eq!(escaped("abc\u{202e}fed"), "abc\\u{202e}fed");
        assert_eq!(escaped("line\u{2028}break"), "line\\u{2028}break");
        let mut s = String::from("nm\x1b]0;pwned\x07");
        escape_in_place(&mut s);
        assert_eq!(s, "nm\\x1b]0;pwned\\x07");
        assert!(!escaped("\x00\x1f\u{85}").chars().any(is_unsafe));
    }
}
