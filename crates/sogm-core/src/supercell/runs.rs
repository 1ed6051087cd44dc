//! Runs of equal labels along a row: the unit in which connectivity enforcement finds
//! components.

/// The maximal runs of equal labels of a row, left to right, as `(label, columns)`
/// (masked runs, label `-1`, included).
pub(crate) struct Runs<'a> {
    row: &'a [i32],
    x: usize,
}

impl<'a> Runs<'a> {
    /// The runs of `row`.
    pub(crate) fn of(row: &'a [i32]) -> Self {
        Self { row, x: 0 }
    }
}

impl Iterator for Runs<'_> {
    type Item = (i32, std::ops::Range<usize>);

    #[inline]
    fn next(&mut self) -> Option<Self::Item> {
        let start = self.x;
        let &label = self.row.get(start)?;
        let mut end = start + 1;
        while end < self.row.len() && self.row[end] == label {
            end += 1;
        }
        self.x = end;
        Some((label, start..end))
    }
}

#[cfg(test)]
mod tests {
    use super::Runs;

    #[test]
    fn runs_cover_the_row_in_maximal_pieces() {
        let runs: Vec<_> = Runs::of(&[3, 3, -1, 0, 0, 0, 3]).collect();
        assert_eq!(runs, vec![(3, 0..2), (-1, 2..3), (0, 3..6), (3, 6..7)]);
        assert_eq!(Runs::of(&[]).count(), 0);
    }
}
