//! f32 values as integers in `f32::total_cmp`'s order: the tracker's medians and percentiles
//! select on these keys, so the bit transform `total_cmp` applies to both sides of every
//! comparison is done once per value (the same element is selected, so the same bits come
//! out).

/// `f32::total_cmp`'s transform of an f32's bits (negative values' magnitude bits flipped):
/// its own inverse.
fn total_order_flip(bits: i32) -> i32 {
    bits ^ (((bits >> 31) as u32) >> 1) as i32
}

/// An integer whose order is `f32::total_cmp`'s.
pub(crate) fn total_order_key(v: f32) -> i32 {
    total_order_flip(v.to_bits() as i32)
}

/// The f32 of a [`total_order_key`].
pub(crate) fn from_total_order_key(key: i32) -> f32 {
    f32::from_bits(total_order_flip(key) as u32)
}

#[cfg(test)]
mod tests {
    #[test]
    fn total_order_keys_sort_as_total_cmp_and_invert() {
        let vals = [
            -1.5f32,
            -0.0,
            0.0,
            1e-30,
            0.25,
            3.0,
            -7.0,
            f32::MAX,
            f32::MIN,
        ];
        for &a in &vals {
            assert_eq!(
                super::from_total_order_key(super::total_order_key(a)).to_bits(),
                a.to_bits()
            );
            for &b in &vals {
                let (ka, kb) = (super::total_order_key(a), super::total_order_key(b));
                assert_eq!(ka.cmp(&kb), a.total_cmp(&b));
            }
        }
    }
}
