//! What the fuzz targets share: sizes, flags and numbers read out of the input bytes.

/// The byte at `i`, or 0 past the end of the input.
pub fn byte(data: &[u8], i: usize) -> u8 {
    data.get(i).copied().unwrap_or(0)
}

/// The input from `start` on as little-endian doubles (NaN, infinities and subnormals
/// included), one per call, then `default` for ever.
pub fn numbers(data: &[u8], start: usize, default: f64) -> impl FnMut() -> f64 + '_ {
    let mut doubles = data
        .get(start..)
        .unwrap_or(&[])
        .chunks_exact(8)
        .map(|b| f64::from_le_bytes(b.try_into().expect("eight bytes")));
    move || doubles.next().unwrap_or(default)
}

/// A raw number as a common factor: itself when finite and not zero, else 1.
pub fn factor(raw: f64) -> f64 {
    if raw.is_finite() && raw != 0.0 {
        raw
    } else {
        1.0
    }
}

/// A size from the byte at `i`: `1..=most`.
pub fn size(data: &[u8], i: usize, most: usize) -> usize {
    1 + byte(data, i) as usize % most
}
