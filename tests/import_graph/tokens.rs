//! The tokens of Rust source the graph reads: identifiers and punctuation, with comments,
//! strings and lifetimes skipped.

#![allow(unused_imports)]
use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet, VecDeque};
use std::path::{Path, PathBuf};

#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Tok {
    Ident(String),
    Str(String),
    /// `::`
    Path,
    Punct(char),
}

/// The tokens of a Rust source with their line numbers; comments are dropped, literals
/// kept whole (strings as [`Tok::Str`], characters and numbers as punctuation `'0'`).
pub(crate) fn tokenize(src: &str) -> Vec<(Tok, usize)> {
    let c: Vec<char> = src.chars().collect();
    let mut out = Vec::new();
    let (mut i, mut line) = (0, 1);
    let is_ident = |ch: char| ch == '_' || ch.is_alphanumeric();
    while i < c.len() {
        let ch = c[i];
        let next = c.get(i + 1).copied().unwrap_or('\0');
        if ch == '\n' {
            line += 1;
            i += 1;
        } else if ch.is_whitespace() {
            i += 1;
        } else if ch == '/' && next == '/' {
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
        } else if ch == '/' && next == '*' {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    if c[i] == '\n' {
                        line += 1;
                    }
                    i += 1;
                }
            }
        } else if let Some((len, hashes)) = raw_string_start(&c[i..]) {
            // r"..", r#".."#, br"..": up to the quote followed by as many hashes.
            let start_line = line;
            let mut j = i + len;
            let mut text = String::new();
            while j < c.len() {
                if c[j] == '"'
                    && c[j + 1..]
                        .iter()
                        .take(hashes)
                        .filter(|&&h| h == '#')
                        .count()
                        == hashes
                {
                    j += 1 + hashes;
                    break;
                }
                if c[j] == '\n' {
                    line += 1;
                }
                text.push(c[j]);
                j += 1;
            }
            out.push((Tok::Str(text), start_line));
            i = j;
        } else if ch == '"' || ((ch == 'b' || ch == 'c') && next == '"') {
            let start_line = line;
            let mut j = if ch == '"' { i + 1 } else { i + 2 };
            let mut text = String::new();
            while j < c.len() && c[j] != '"' {
                if c[j] == '\\' {
                    j += 1;
                }
                if c.get(j) == Some(&'\n') {
                    line += 1;
                }
                if let Some(&x) = c.get(j) {
                    text.push(x);
                }
                j += 1;
            }
            out.push((Tok::Str(text), start_line));
            i = j + 1;
        } else if ch == '\'' || (ch == 'b' && next == '\'') {
            // A character literal ('x', '\n', b'x') or a lifetime ('a, 'static).
            let j = if ch == 'b' { i + 1 } else { i };
            if c.get(j + 1) == Some(&'\\') {
                // Past the escaped character, to the closing quote.
                let mut k = j + 3;
                while k < c.len() && c[k] != '\'' {
                    k += 1;
                }
                out.push((Tok::Punct('0'), line));
                i = k + 1;
            } else if c.get(j + 2) == Some(&'\'') {
                out.push((Tok::Punct('0'), line));
                i = j + 3;
            } else {
                let mut k = j + 1;
                while k < c.len() && is_ident(c[k]) {
                    k += 1;
                }
                out.push((Tok::Punct('\''), line));
                i = k;
            }
        } else if ch.is_ascii_digit() {
            let mut j = i;
            while j < c.len()
                && (is_ident(c[j])
                    || (c[j] == '.' && c.get(j + 1).is_some_and(|d| d.is_ascii_digit())))
            {
                j += 1;
            }
            out.push((Tok::Punct('0'), line));
            i = j;
        } else if is_ident(ch) {
            let mut j = i;
            while j < c.len() && is_ident(c[j]) {
                j += 1;
            }
            let word: String = c[i..j].iter().collect();
            // Raw identifiers: r#type.
            if word == "r" && c.get(j) == Some(&'#') && c.get(j + 1).is_some_and(|&x| is_ident(x)) {
                let mut k = j + 1;
                while k < c.len() && is_ident(c[k]) {
                    k += 1;
                }
                out.push((Tok::Ident(c[j + 1..k].iter().collect()), line));
                i = k;
            } else {
                out.push((Tok::Ident(word), line));
                i = j;
            }
        } else if ch == ':' && next == ':' {
            out.push((Tok::Path, line));
            i += 2;
        } else {
            out.push((Tok::Punct(ch), line));
            i += 1;
        }
    }
    out
}

/// The length of a raw string's opening (`r#"`: 3) and its number of hashes.
pub(crate) fn raw_string_start(c: &[char]) -> Option<(usize, usize)> {
    let mut i = 0;
    if matches!(c.first(), Some('b') | Some('c')) {
        i += 1;
    }
    if c.get(i) != Some(&'r') {
        return None;
    }
    i += 1;
    let mut hashes = 0;
    while c.get(i) == Some(&'#') {
        hashes += 1;
        i += 1;
    }
    (c.get(i) == Some(&'"')).then_some((i + 1, hashes))
}
