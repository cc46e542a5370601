//! Medians, spreads and the number formats of the report's tables.

/// Median of `values` (mean of the two middle values for an even count); `None`
/// when empty. NaNs are not expected (the metrics return `None` instead).
pub fn median(values: &[f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    })
}

/// Median, minimum and maximum of some values, and how many there were out of how
/// many runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spread {
    /// Median.
    pub median: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Values present.
    pub count: usize,
    /// Runs (values present or not).
    pub total: usize,
}

impl Spread {
    /// The spread of the present values among `values`; `None` when none is.
    pub fn of(values: &[Option<f64>]) -> Option<Spread> {
        let present: Vec<f64> = values.iter().flatten().copied().collect();
        let median = median(&present)?;
        Some(Spread {
            median,
            min: present.iter().copied().fold(f64::INFINITY, f64::min),
            max: present.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            count: present.len(),
            total: values.len(),
        })
    }
}

/// How a number is printed in a table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Fixed decimals.
    Fixed(usize),
    /// Significant digits (for times spanning several orders of magnitude).
    Sig(usize),
}

/// Formats one number.
pub fn num(x: f64, f: Format) -> String {
    match f {
        Format::Fixed(d) => format!("{x:.d$}"),
        Format::Sig(s) => {
            if x == 0.0 || !x.is_finite() {
                return format!("{x}");
            }
            let mag = x.abs().log10().floor() as i64;
            let decimals = (s as i64 - 1 - mag).max(0) as usize;
            format!("{x:.decimals$}")
        }
    }
}

/// Formats a spread: `median [min, max]`, with ` (k/n)` when only `k` of `n`
/// runs had a value, a single value alone, and `n/a` when no run had one.
pub fn cell(values: &[Option<f64>], f: Format) -> String {
    match Spread::of(values) {
        None => "n/a".into(),
        Some(s) => {
            let mut out = if s.count == 1 {
                num(s.median, f)
            } else {
                format!(
                    "{} [{}, {}]",
                    num(s.median, f),
                    num(s.min, f),
                    num(s.max, f)
                )
            };
            if s.count < s.total {
                out.push_str(&format!(" ({}/{})", s.count, s.total));
            }
            out
        }
    }
}

/// Formats only the median (`n/a` when none).
pub fn median_cell(values: &[Option<f64>], f: Format) -> String {
    match Spread::of(values) {
        None => "n/a".into(),
        Some(s) => num(s.median, f),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn medians() {
        assert_eq!(median(&[]), None);
        assert_eq!(median(&[3.0]), Some(3.0));
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), Some(2.5));
    }

    #[test]
    fn cells() {
        assert_eq!(cell(&[], Format::Fixed(2)), "n/a");
        assert_eq!(cell(&[None, None], Format::Fixed(2)), "n/a");
        assert_eq!(cell(&[Some(0.5)], Format::Fixed(3)), "0.500");
        assert_eq!(
            cell(&[Some(0.5), Some(0.25), None], Format::Fixed(2)),
            "0.38 [0.25, 0.50] (2/3)"
        );
        assert_eq!(num(0.0012345, Format::Sig(3)), "0.00123");
        assert_eq!(num(12.345, Format::Sig(3)), "12.3");
        assert_eq!(num(1234.5, Format::Sig(3)), "1234");
    }
}
