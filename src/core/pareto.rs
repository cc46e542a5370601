//! Pareto dominance on objective vectors (all objectives minimized).

/// Objective vector `[time, cost, robot_count]`, all minimized.
pub type Point = [f64; 3];

/// Absolute tolerance used when comparing objective values for equality, scaled by
/// the magnitude of the values (`tol * max(1, |x|)`).
pub const EQ_TOL: f64 = 1e-9;

/// True when `x` and `y` are equal within [`EQ_TOL`] (scaled by magnitude).
#[inline]
pub fn approx_eq(x: f64, y: f64) -> bool {
    (x - y).abs() <= EQ_TOL * x.abs().max(y.abs()).max(1.0)
}

/// True when the two vectors are equal in every objective (within [`EQ_TOL`]).
#[inline]
pub fn same_point(a: &Point, b: &Point) -> bool {
    approx_eq(a[0], b[0]) && approx_eq(a[1], b[1]) && approx_eq(a[2], b[2])
}

/// `a` weakly dominates `b`: no worse in every objective (equal within tolerance
/// counts as no worse).
#[inline]
pub fn weakly_dominates(a: &Point, b: &Point) -> bool {
    (0..3).all(|k| a[k] <= b[k] || approx_eq(a[k], b[k]))
}

/// `a` dominates `b`: weakly dominates and is not the same point.
#[inline]
pub fn dominates(a: &Point, b: &Point) -> bool {
    weakly_dominates(a, b) && !same_point(a, b)
}

/// Indices of the non-dominated points, each distinct objective vector once (the
/// first occurrence is kept). O(n^2), for reporting and tests; the optimizers keep
/// their own incremental [`crate::core::problem::Archive`].
pub fn nondominated_indices(points: &[Point]) -> Vec<usize> {
    let mut keep: Vec<usize> = Vec::new();
    'outer: for (i, p) in points.iter().enumerate() {
        for (j, q) in points.iter().enumerate() {
            if i != j && dominates(q, p) {
                continue 'outer;
            }
        }
        if keep.iter().any(|&k| same_point(&points[k], p)) {
            continue;
        }
        keep.push(i);
    }
    keep
}

/// The non-dominated subset of `points`, each distinct vector once.
pub fn nondominated(points: &[Point]) -> Vec<Point> {
    nondominated_indices(points)
        .into_iter()
        .map(|i| points[i])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn dominance_basics() {
        let a = [1.0, 2.0, 3.0];
        let b = [1.0, 2.0, 4.0];
        assert!(dominates(&a, &b));
        assert!(!dominates(&b, &a));
        assert!(!dominates(&a, &a));
        assert!(weakly_dominates(&a, &a));
        let c = [0.5, 3.0, 3.0];
        assert!(!dominates(&a, &c) && !dominates(&c, &a));
    }

    #[test]
    fn nondominated_keeps_equal_vectors_once() {
        let pts = [
            [1.0, 1.0, 1.0],
            [1.0, 1.0, 1.0],
            [2.0, 0.0, 1.0],
            [2.0, 2.0, 2.0],
        ];
        assert_eq!(nondominated_indices(&pts), vec![0, 2]);
    }

    fn point() -> impl Strategy<Value = Point> {
        (0u8..5, 0u8..5, 0u8..5).prop_map(|(a, b, c)| [a as f64, b as f64, c as f64])
    }

    proptest! {
        #[test]
        fn dominance_is_irreflexive_antisymmetric_transitive(a in point(), b in point(), c in point()) {
            prop_assert!(!dominates(&a, &a));
            prop_assert!(!(dominates(&a, &b) && dominates(&b, &a)));
            if dominates(&a, &b) && dominates(&b, &c) {
                prop_assert!(dominates(&a, &c));
            }
        }

        #[test]
        fn nondominated_set_is_mutually_nondominated_and_covers(pts in prop::collection::vec(point(), 0..30)) {
            let nd = nondominated(&pts);
            for x in &nd {
                for y in &nd {
                    prop_assert!(!dominates(x, y));
                }
            }
            for p in &pts {
                prop_assert!(nd.iter().any(|q| weakly_dominates(q, p)));
            }
        }
    }
}
