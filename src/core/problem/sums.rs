//! Column sums of a coalition's extended rows: row by row (vectorized for the
//! common widths), or by bit planes for large coalitions of small integer values.

/// The extended matrix as bit planes, for capabilities that are small
/// non-negative integers (the generator's, and typical hand-made fleets): plane
/// `b` of column `c` has bit `i` set when bit `b` of candidate `i`'s value is 1.
/// A dense coalition's column sums are then `sum_b 2^b popcount(mask & plane)`,
/// about `ew * bits * n / 64` word operations instead of `ew` additions per
/// member (thousands of members in the paper profile). Exact: integer sums below
/// 2^53 are what the row-by-row f64 additions give, to the bit.
#[derive(Debug, Clone)]
pub(super) struct Planes {
    /// 64-bit words per plane.
    words: usize,
    /// Per column, its planes' `(start word, bits)`.
    cols: Vec<(usize, u32)>,
    data: Vec<u64>,
    /// Coalitions of at least this many members use the planes.
    pub(super) dense_from: usize,
}

impl Planes {
    /// Largest value (exclusive) the planes represent.
    const LIMIT: f64 = 256.0;

    /// The planes of `ext` (`n` rows of `ew`), or `None` when some value is not an
    /// integer in `0..LIMIT`.
    pub(super) fn new(ext: &[f64], ew: usize, n: usize) -> Option<Planes> {
        if n == 0
            || !ext
                .iter()
                .all(|&v| (0.0..Self::LIMIT).contains(&v) && v.fract() == 0.0)
        {
            return None;
        }
        let words = n.div_ceil(64);
        let mut cols = Vec::with_capacity(ew);
        let mut data = Vec::new();
        for c in 0..ew {
            let max = (0..n).map(|i| ext[i * ew + c] as u64).max().unwrap_or(0);
            let bits = 64 - max.leading_zeros();
            cols.push((data.len(), bits));
            for b in 0..bits {
                let start = data.len();
                data.resize(start + words, 0);
                for i in 0..n {
                    if (ext[i * ew + c] as u64 >> b) & 1 == 1 {
                        data[start + i / 64] |= 1 << (i % 64);
                    }
                }
            }
        }
        let planes: usize = cols.iter().map(|&(_, b)| b as usize).sum();
        // Row by row costs about ew per member; the planes about `planes * words`
        // for any coalition, plus one step per member for its mask.
        let dense_from = (planes * words / ew.max(1)).max(64);
        Some(Planes {
            words,
            cols,
            data,
            dense_from,
        })
    }

    /// Adds the column sums of `members` to `sums`.
    pub(super) fn add(&self, members: &[u32], sums: &mut [f64]) {
        let mut mask = vec![0u64; self.words];
        for &m in members {
            if let Some(w) = mask.get_mut(m as usize / 64) {
                *w |= 1 << (m % 64);
            }
        }
        #[inline(always)]
        fn count(p: &Planes, mask: &[u64], sums: &mut [f64]) {
            for (s, &(start, bits)) in sums.iter_mut().zip(&p.cols) {
                let mut total = 0u64;
                for b in 0..bits as usize {
                    let plane = &p.data[start + b * p.words..start + (b + 1) * p.words];
                    let ones: u64 = plane
                        .iter()
                        .zip(mask)
                        .map(|(x, y)| u64::from((x & y).count_ones()))
                        .sum();
                    total += ones << b;
                }
                *s += total as f64;
            }
        }
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "popcnt")]
        fn count_popcnt(p: &Planes, mask: &[u64], sums: &mut [f64]) {
            count(p, mask, sums)
        }
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("popcnt") {
                // SAFETY: the CPU has POPCNT, checked just above.
                unsafe { count_popcnt(self, &mask, sums) };
                return;
            }
        }
        count(self, &mask, sums)
    }
}

/// Row-by-row sums for a width known at compile time (unrolled, vectorized).
#[inline(always)]
fn fixed<const W: usize>(ext: &[f64], members: &[u32], sums: &mut [f64]) {
    let mut acc = [0.0f64; W];
    for &m in members {
        let start = m as usize * W;
        if let Some(row) = ext.get(start..start + W) {
            for c in 0..W {
                acc[c] += row[c];
            }
        }
    }
    for (s, a) in sums.iter_mut().zip(acc) {
        *s += a;
    }
}

/// Row-by-row sums, through [`fixed`] for the common widths.
#[inline(always)]
fn any(ext: &[f64], ew: usize, members: &[u32], sums: &mut [f64]) {
    match ew {
        6 => fixed::<6>(ext, members, sums),
        8 => fixed::<8>(ext, members, sums),
        10 => fixed::<10>(ext, members, sums),
        12 => fixed::<12>(ext, members, sums),
        16 => fixed::<16>(ext, members, sums),
        ew => {
            for &m in members {
                let row = &ext[m as usize * ew..(m as usize + 1) * ew];
                for (s, v) in sums.iter_mut().zip(row) {
                    *s += v;
                }
            }
        }
    }
}

// The same code compiled for AVX2 where the CPU has it: each column is
// still summed member after member (no reassociation, no fused
// multiply-add), so the sums are identical on every CPU.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn any_avx2(ext: &[f64], ew: usize, members: &[u32], sums: &mut [f64]) {
    any(ext, ew, members, sums)
}

/// Adds the extended rows (`ew` wide, in `ext`) of `members` into `sums`, row
/// by row.
pub(super) fn gather(ext: &[f64], ew: usize, members: &[u32], sums: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    {
        if members.len() >= 64 && std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            unsafe { any_avx2(ext, ew, members, sums) };
            return;
        }
    }
    any(ext, ew, members, sums)
}
