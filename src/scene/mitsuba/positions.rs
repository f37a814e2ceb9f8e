//! Line and column of byte offsets in a scene file's text, found incrementally: the parser
//! asks for the position of every element in document order, so each question scans only
//! the text since the previous one, and loading stays linear in the size of the file
//! (a scan from the start of the text for every element would make it quadratic).
//!
//! Lines and columns are counted as roxmltree counts them in its own messages: 1-based,
//! a line ends at `\n`, a column counts characters (not bytes) since the line's start.

use std::cell::Cell;

/// The text of one file and the last position asked for.
pub struct Positions<'t> {
    text: &'t str,
    /// (byte offset, line, column) of the last position computed.
    cursor: Cell<(usize, u32, u32)>,
}

impl<'t> Positions<'t> {
    pub fn new(text: &'t str) -> Positions<'t> {
        Positions {
            text,
            cursor: Cell::new((0, 1, 1)),
        }
    }

    /// The (line, column) of byte `offset` (clamped to the text; an offset inside a
    /// character counts from the character's start). Linear in the distance from the
    /// previous question when moving forward; a question before it rescans from the start.
    pub fn at(&self, offset: usize) -> (u32, u32) {
        let mut end = offset.min(self.text.len());
        while !self.text.is_char_boundary(end) {
            end -= 1;
        }
        let (mut from, mut line, mut col) = self.cursor.get();
        if end < from {
            (from, line, col) = (0, 1, 1);
        }
        for c in self.text[from..end].chars() {
            if c == '\n' {
                line += 1;
                col = 1;
            } else {
                col += 1;
            }
        }
        self.cursor.set((end, line, col));
        (line, col)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_match_roxmltree_in_any_order() {
        let text = "<a>\n  <b é=\"1\"/>\r\n\n<c/>ü<d/>\n</a>";
        let doc = roxmltree::Document::parse(text).unwrap();
        let p = Positions::new(text);
        let offsets: Vec<usize> = (0..=text.len() + 3).collect();
        // Forward, then backward, then forward again.
        for &o in offsets.iter().chain(offsets.iter().rev()).chain(&offsets) {
            if text.is_char_boundary(o.min(text.len())) {
                let want = doc.text_pos_at(o);
                assert_eq!(p.at(o), (want.row, want.col), "offset {o}");
            }
        }
    }

    #[test]
    fn a_long_single_line_is_scanned_once() {
        let text = "<s>".repeat(200_000);
        let p = Positions::new(&text);
        let t = std::time::Instant::now();
        for i in 0..200_000 {
            assert_eq!(p.at(3 * i), (1, 3 * i as u32 + 1));
        }
        assert!(t.elapsed() < std::time::Duration::from_secs(5));
    }
}
