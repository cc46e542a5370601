//! Quality metrics of Pareto fronts (spec "Metrics", paper section V.A, plus
//! hypervolume), on objective vectors ([`Point`], all minimized).
//!
//! - Reference set ([`reference_set`]): the true front where known, else the
//!   non-dominated union of the fronts being compared.
//! - Error ratio ([`error_ratio`]), set coverage ([`set_coverage`]), Schott spacing
//!   ([`spacing`], [`spacing_normalized`]) and exact 3-D hypervolume
//!   ([`hypervolume`], [`hypervolume_against`]).
//! - [`MetricsReport`]: all of them for a set of named fronts, serializable.
//!
//! Equality of objective vectors is [`same_point`]: per coordinate
//! `|x - y| <= 1e-9 * max(1, |x|, |y|)` (absolute 1e-9, scaled by magnitude).
//! Metrics undefined on empty input return `None` rather than NaN.

use std::cmp::Ordering;
use std::collections::BTreeMap;

pub use super::pareto::Point;
use super::pareto::{nondominated, same_point, weakly_dominates};

/// Reference point of the hypervolume in every normalized objective.
pub const HV_REFERENCE: f64 = 1.1;

/// The reference set: non-dominated union of `fronts`, each distinct objective
/// vector once (see [`nondominated`]).
pub fn reference_set(fronts: &[&[Point]]) -> Vec<Point> {
    let all: Vec<Point> = fronts.iter().flat_map(|f| f.iter().copied()).collect();
    nondominated(&all)
}

/// Ideal (per-objective minimum) and nadir (per-objective maximum) of `points`;
/// `None` when empty. On a reference set (non-dominated) the maximum is its nadir.
pub fn ideal_nadir(points: &[Point]) -> Option<(Point, Point)> {
    let first = points.first()?;
    let mut ideal = *first;
    let mut nadir = *first;
    for p in &points[1..] {
        for k in 0..3 {
            ideal[k] = ideal[k].min(p[k]);
            nadir[k] = nadir[k].max(p[k]);
        }
    }
    Some((ideal, nadir))
}

/// Normalizes `p` by `ideal`/`nadir`: `(x - ideal) / (nadir - ideal)` per
/// objective; an objective whose range is 0 (or negative, or not finite) maps to 0.
pub fn normalize(p: &Point, ideal: &Point, nadir: &Point) -> Point {
    let mut out = [0.0; 3];
    for k in 0..3 {
        let range = nadir[k] - ideal[k];
        if range > 0.0 && range.is_finite() {
            out[k] = (p[k] - ideal[k]) / range;
        }
    }
    out
}

/// Error ratio: the share of `front`'s points that are not in `reference` (no
/// reference point is [`same_point`]). Every point of `front` counts, duplicates
/// included. `None` when `front` is empty.
pub fn error_ratio(front: &[Point], reference: &[Point]) -> Option<f64> {
    if front.is_empty() {
        return None;
    }
    let missing = front
        .iter()
        .filter(|p| !reference.iter().any(|r| same_point(p, r)))
        .count();
    Some(missing as f64 / front.len() as f64)
}

/// Set coverage `SC(A, B)`: the share of `b`'s points weakly dominated by some
/// point of `a` ([`weakly_dominates`], equal within tolerance counts). `None` when
/// `b` is empty; `Some(0.0)` when only `a` is empty.
pub fn set_coverage(a: &[Point], b: &[Point]) -> Option<f64> {
    if b.is_empty() {
        return None;
    }
    let covered = b
        .iter()
        .filter(|q| a.iter().any(|p| weakly_dominates(p, q)))
        .count();
    Some(covered as f64 / b.len() as f64)
}

/// Manhattan (L1) distance.
fn manhattan(a: &Point, b: &Point) -> f64 {
    (0..3).map(|k| (a[k] - b[k]).abs()).sum()
}

/// Schott's spacing on raw objective values: `d_i` = Manhattan distance from
/// point `i` to its nearest other point, `S = sqrt(sum_i (mean(d) - d_i)^2 / (n-1))`.
/// `None` when fewer than 2 points. O(n^2).
pub fn spacing(front: &[Point]) -> Option<f64> {
    let n = front.len();
    if n < 2 {
        return None;
    }
    let d: Vec<f64> = front
        .iter()
        .enumerate()
        .map(|(i, p)| {
            front
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, q)| manhattan(p, q))
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    let mean = d.iter().sum::<f64>() / n as f64;
    let ss: f64 = d.iter().map(|di| (mean - di).powi(2)).sum();
    Some((ss / (n as f64 - 1.0)).sqrt())
}

/// [`spacing`] on objectives normalized by `ideal`/`nadir` (those of the
/// reference set; see [`normalize`]: an objective with range 0 is mapped to 0 and so
/// drops out of the distances). `None` when fewer than 2 points.
pub fn spacing_normalized(front: &[Point], ideal: &Point, nadir: &Point) -> Option<f64> {
    let normalized: Vec<Point> = front.iter().map(|p| normalize(p, ideal, nadir)).collect();
    spacing(&normalized)
}

/// `f64` ordered by `total_cmp`, as a `BTreeMap` key.
#[derive(Debug, Clone, Copy)]
struct Key(f64);

impl PartialEq for Key {
    fn eq(&self, other: &Self) -> bool {
        self.0.total_cmp(&other.0) == Ordering::Equal
    }
}
impl Eq for Key {}
impl PartialOrd for Key {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Key {
    fn cmp(&self, other: &Self) -> Ordering {
        self.0.total_cmp(&other.0)
    }
}

/// 2-D non-dominated staircase (x ascending, y strictly descending) with the area
/// it dominates inside `[.., r] x [.., r]`, maintained incrementally.
struct Staircase {
    steps: BTreeMap<Key, f64>,
    area: f64,
    r: f64,
}

impl Staircase {
    fn new(r: f64) -> Self {
        Staircase {
            steps: BTreeMap::new(),
            area: 0.0,
            r,
        }
    }

    /// Adds the point `(x, y)` (both `< r`), updating the dominated area.
    fn insert(&mut self, x: f64, y: f64) {
        // Weakly dominated by the step with the largest x' <= x (it has the
        // smallest y among those with x' <= x)?
        if let Some((_, &y0)) = self.steps.range(..=Key(x)).next_back() {
            if y0 <= y {
                return;
            }
        }
        // Walk the columns [x, next step not dominated by (x, y)): the existing
        // coverage there starts at cur_y (the predecessor's y, or r), lowered by
        // each step that the new point removes.
        let mut cur_y = self
            .steps
            .range(..Key(x))
            .next_back()
            .map_or(self.r, |(_, &v)| v);
        let mut cur_x = x;
        let mut end_x = self.r;
        let mut removed: Vec<Key> = Vec::new();
        let mut added = 0.0;
        for (k, &v) in self.steps.range(Key(x)..) {
            if v >= y {
                added += (k.0 - cur_x) * (cur_y - y);
                cur_x = k.0;
                cur_y = v;
                removed.push(*k);
            } else {
                end_x = k.0;
                break;
            }
        }
        added += (end_x - cur_x) * (cur_y - y);
        for k in &removed {
            self.steps.remove(k);
        }
        self.steps.insert(Key(x), y);
        self.area += added;
    }
}

/// Exact hypervolume of `front` with objectives normalized to `[0, 1]` by `ideal`
/// and `nadir` (see [`normalize`]: an objective with `nadir == ideal` maps to 0) and
/// reference point [`HV_REFERENCE`] (1.1) in every objective.
///
/// Points not strictly below the reference point in every normalized objective
/// (or with NaN) contribute nothing. When `ideal` is at most every point the result
/// is in `[0, 1.1^3]`. Sweep over the third objective with an incremental 2-D
/// staircase in a `BTreeMap`: O(n log n) plus the sort.
pub fn hypervolume(front: &[Point], ideal: &Point, nadir: &Point) -> f64 {
    let r = HV_REFERENCE;
    let mut pts: Vec<Point> = front
        .iter()
        .map(|p| normalize(p, ideal, nadir))
        .filter(|q| q.iter().all(|&v| v < r && v.is_finite()))
        .collect();
    pts.sort_by(|a, b| a[2].total_cmp(&b[2]));
    let mut stairs = Staircase::new(r);
    let mut volume = 0.0;
    for (i, p) in pts.iter().enumerate() {
        stairs.insert(p[0], p[1]);
        let next_z = pts.get(i + 1).map_or(r, |q| q[2]);
        volume += stairs.area * (next_z - p[2]);
    }
    volume
}

/// [`hypervolume`] with ideal and nadir of `reference` (see [`ideal_nadir`]);
/// `None` when `reference` is empty.
pub fn hypervolume_against(front: &[Point], reference: &[Point]) -> Option<f64> {
    let (ideal, nadir) = ideal_nadir(reference)?;
    Some(hypervolume(front, &ideal, &nadir))
}

/// The metrics of one front within a [`MetricsReport`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FrontMetrics {
    /// Name of the front (e.g. the optimizer).
    pub name: String,
    /// Number of distinct non-dominated points of the front.
    pub size: usize,
    /// [`error_ratio`] against the reference set (`None` if the front is empty).
    pub error_ratio: Option<f64>,
    /// [`spacing`] on raw objectives (`None` below 2 points).
    pub spacing: Option<f64>,
    /// [`spacing_normalized`] by the reference set's ideal/nadir.
    pub spacing_normalized: Option<f64>,
    /// [`hypervolume`] normalized by the reference set's ideal/nadir (`None` when
    /// the reference set is empty).
    pub hypervolume: Option<f64>,
}

/// All metrics for a set of named fronts, serializable for the CLI.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MetricsReport {
    /// True when the reference set is a given true front, false when it is the
    /// non-dominated union of the fronts.
    pub reference_is_true_front: bool,
    /// Number of points of the reference set.
    pub reference_size: usize,
    /// Ideal point of the reference set (`None` when it is empty).
    pub ideal: Option<Point>,
    /// Nadir point of the reference set (`None` when it is empty).
    pub nadir: Option<Point>,
    /// Per-front metrics, in input order.
    pub fronts: Vec<FrontMetrics>,
    /// `coverage[i][j]` = [`set_coverage`]`(front i, front j)` for every ordered
    /// pair, diagonal included (`None` when front j is empty).
    pub coverage: Vec<Vec<Option<f64>>>,
}

impl MetricsReport {
    /// Computes the report. Each front is first reduced to its distinct
    /// non-dominated points ([`nondominated`]); the reference set is
    /// `nondominated(true_front)` when given, else [`reference_set`] of the fronts.
    pub fn compute(fronts: &[(&str, &[Point])], true_front: Option<&[Point]>) -> MetricsReport {
        let cleaned: Vec<Vec<Point>> = fronts.iter().map(|(_, f)| nondominated(f)).collect();
        let reference = match true_front {
            Some(t) => nondominated(t),
            None => {
                let refs: Vec<&[Point]> = cleaned.iter().map(Vec::as_slice).collect();
                reference_set(&refs)
            }
        };
        let bounds = ideal_nadir(&reference);
        let per_front = fronts
            .iter()
            .zip(&cleaned)
            .map(|((name, _), f)| FrontMetrics {
                name: (*name).to_string(),
                size: f.len(),
                error_ratio: error_ratio(f, &reference),
                spacing: spacing(f),
                spacing_normalized: bounds
                    .and_then(|(ideal, nadir)| spacing_normalized(f, &ideal, &nadir)),
                hypervolume: bounds.map(|(ideal, nadir)| hypervolume(f, &ideal, &nadir)),
            })
            .collect();
        let coverage = cleaned
            .iter()
            .map(|a| cleaned.iter().map(|b| set_coverage(a, b)).collect())
            .collect();
        MetricsReport {
            reference_is_true_front: true_front.is_some(),
            reference_size: reference.len(),
            ideal: bounds.map(|b| b.0),
            nadir: bounds.map(|b| b.1),
            fronts: per_front,
            coverage,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const Z: Point = [0.0, 0.0, 0.0];
    const ONE: Point = [1.0, 1.0, 1.0];

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12
    }

    /// Exact hypervolume by inclusion–exclusion over subsets (normalized points,
    /// reference 1.1). For up to ~12 points.
    fn hv_inclusion_exclusion(pts: &[Point]) -> f64 {
        let r = HV_REFERENCE;
        let pts: Vec<Point> = pts
            .iter()
            .copied()
            .filter(|p| p.iter().all(|&v| v < r))
            .collect();
        let n = pts.len();
        let mut total = 0.0;
        for mask in 1u32..(1u32 << n) {
            let mut corner = [f64::NEG_INFINITY; 3];
            for (i, p) in pts.iter().enumerate() {
                if mask & (1 << i) != 0 {
                    for k in 0..3 {
                        corner[k] = corner[k].max(p[k]);
                    }
                }
            }
            let vol: f64 = corner.iter().map(|c| r - c).product();
            if mask.count_ones() % 2 == 1 {
                total += vol;
            } else {
                total -= vol;
            }
        }
        total
    }

    /// Exact hypervolume on the grid of point coordinates: a grid cell lies in the
    /// dominated union iff its lower corner is weakly dominated by some point.
    fn hv_grid(pts: &[Point]) -> f64 {
        let r = HV_REFERENCE;
        let pts: Vec<Point> = pts
            .iter()
            .copied()
            .filter(|p| p.iter().all(|&v| v < r))
            .collect();
        let axis = |k: usize| {
            let mut v: Vec<f64> = pts.iter().map(|p| p[k]).collect();
            v.push(r);
            v.sort_by(f64::total_cmp);
            v.dedup();
            v
        };
        let (ax, ay, az) = (axis(0), axis(1), axis(2));
        let mut total = 0.0;
        for xs in ax.windows(2) {
            for ys in ay.windows(2) {
                for zs in az.windows(2) {
                    let c = [xs[0], ys[0], zs[0]];
                    if pts.iter().any(|p| (0..3).all(|k| p[k] <= c[k])) {
                        total += (xs[1] - xs[0]) * (ys[1] - ys[0]) * (zs[1] - zs[0]);
                    }
                }
            }
        }
        total
    }

    #[test]
    fn hypervolume_single_point() {
        assert!(close(hypervolume(&[Z], &Z, &ONE), 1.1f64.powi(3)));
        assert!(close(
            hypervolume(&[[0.5, 0.5, 0.5]], &Z, &ONE),
            0.6f64.powi(3)
        ));
        assert!(close(hypervolume(&[ONE], &Z, &ONE), 0.1f64.powi(3)));
        assert_eq!(hypervolume(&[], &Z, &ONE), 0.0);
    }

    #[test]
    fn hypervolume_two_points() {
        // 1.1*1.1*0.6 + 0.6*0.6*1.1 - 0.6^3 = 0.726 + 0.396 - 0.216 = 0.906.
        let pts = [[0.0, 0.0, 0.5], [0.5, 0.5, 0.0]];
        assert!(close(hypervolume(&pts, &Z, &ONE), 0.906));
    }

    #[test]
    fn hypervolume_three_axis_points() {
        // Unit vectors: 3 * 0.121 - 3 * 0.011 + 0.001 = 0.331.
        let pts = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert!(close(hypervolume(&pts, &Z, &ONE), 0.331));
        assert!(close(hv_inclusion_exclusion(&pts), 0.331));
        assert!(close(hv_grid(&pts), 0.331));
    }

    #[test]
    fn hypervolume_normalizes_by_reference() {
        // Normalized: [0, 1, 0] and [1, 0, 1]: 0.121 + 0.011 - 0.001 = 0.131.
        let front = [[10.0, 100.0, 1.0], [20.0, 50.0, 3.0]];
        assert!(close(hypervolume_against(&front, &front).unwrap(), 0.131));
        assert_eq!(hypervolume_against(&front, &[]), None);
    }

    #[test]
    fn hypervolume_degenerate_objective_and_beyond_reference() {
        // Robots constant: that objective maps to 0, factor 1.1.
        // Normalized [0, 1, 0], [1, 0, 0]: 1.1 * (1.1*0.1 + 0.1*1.1 - 0.01) = 0.231.
        let front = [[1.0, 4.0, 3.0], [2.0, 2.0, 3.0]];
        assert!(close(hypervolume_against(&front, &front).unwrap(), 0.231));
        // A point at 1.2 in one objective contributes nothing; exactly 1.1 neither.
        let pts = [[1.2, 0.0, 0.0], [0.0, 1.1, 0.0]];
        assert_eq!(hypervolume(&pts, &Z, &ONE), 0.0);
        assert!(close(hypervolume(&[[1.2, 0.0, 0.0], Z], &Z, &ONE), 1.331));
        // NaN ignored.
        assert!(close(
            hypervolume(&[[f64::NAN, 0.0, 0.0], Z], &Z, &ONE),
            1.331
        ));
    }

    #[test]
    fn hypervolume_matches_exact_checks_on_fixed_set() {
        let pts = [
            [0.1, 0.9, 0.4],
            [0.5, 0.2, 0.7],
            [0.9, 0.1, 0.1],
            [0.3, 0.3, 0.9],
            [0.2, 0.6, 0.2],
            [0.7, 0.5, 0.0],
            [0.0, 1.0, 1.0],
            [0.4, 0.4, 0.4],
        ];
        let hv = hypervolume(&pts, &Z, &ONE);
        assert!((hv - hv_inclusion_exclusion(&pts)).abs() < 1e-12);
        assert!((hv - hv_grid(&pts)).abs() < 1e-12);
    }

    #[test]
    fn error_ratio_cases() {
        let reference = [[1.0, 1.0, 1.0], [0.0, 2.0, 1.0]];
        assert_eq!(error_ratio(&reference, &reference), Some(0.0));
        assert_eq!(
            error_ratio(&[[1.0, 1.0, 1.0], [2.0, 2.0, 2.0]], &reference),
            Some(0.5)
        );
        assert_eq!(error_ratio(&[[5.0, 5.0, 5.0]], &reference), Some(1.0));
        assert_eq!(error_ratio(&[], &reference), None);
        // Within tolerance counts as equal; 1e-6 off does not.
        assert_eq!(
            error_ratio(&[[1.0 + 1e-12, 1.0, 1.0]], &reference),
            Some(0.0)
        );
        assert_eq!(
            error_ratio(&[[1.0 + 1e-6, 1.0, 1.0]], &reference),
            Some(1.0)
        );
        // Relative tolerance for large values.
        assert_eq!(
            error_ratio(&[[1e6 + 1e-4, 0.0, 0.0]], &[[1e6, 0.0, 0.0]]),
            Some(0.0)
        );
    }

    #[test]
    fn set_coverage_cases() {
        let a = [[1.0, 1.0, 1.0]];
        let b = [
            [2.0, 2.0, 2.0],
            [1.0, 1.0, 1.0],
            [0.0, 5.0, 1.0],
            [1.0, 3.0, 1.0],
        ];
        // a covers [2,2,2], [1,1,1] (equal), [1,3,1]; not [0,5,1].
        assert_eq!(set_coverage(&a, &b), Some(0.75));
        // b covers a (contains it).
        assert_eq!(set_coverage(&b, &a), Some(1.0));
        assert_eq!(set_coverage(&a, &[]), None);
        assert_eq!(set_coverage(&[], &a), Some(0.0));
        assert_eq!(set_coverage(&b, &b), Some(1.0));
        // Absolutely better.
        let worse = [[3.0, 3.0, 3.0]];
        assert_eq!(set_coverage(&a, &worse), Some(1.0));
        assert_eq!(set_coverage(&worse, &a), Some(0.0));
    }

    #[test]
    fn spacing_cases() {
        assert_eq!(spacing(&[]), None);
        assert_eq!(spacing(&[Z]), None);
        // Two points: d = [3, 3], S = 0.
        assert_eq!(spacing(&[Z, [1.0, 1.0, 1.0]]), Some(0.0));
        // Evenly spaced on a line: S = 0.
        let even = [
            [0.0, 3.0, 1.0],
            [1.0, 2.0, 1.0],
            [2.0, 1.0, 1.0],
            [3.0, 0.0, 1.0],
        ];
        assert!(close(spacing(&even).unwrap(), 0.0));
        // Points 0, 1, 3 on the time axis: d = [1, 1, 2], mean 4/3,
        // sum sq = 1/9 + 1/9 + 4/9 = 2/3, / 2 = 1/3, S = sqrt(1/3).
        let pts = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [3.0, 0.0, 0.0]];
        assert!(close(spacing(&pts).unwrap(), (1.0f64 / 3.0).sqrt()));
        // Manhattan, not Euclidean: d([0,0,0],[1,1,0]) = 2.
        let pts = [[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [4.0, 1.0, 0.0]];
        // d = [2, 2, 3], mean 7/3, sq = 1/9 + 1/9 + 4/9, S = sqrt(1/3).
        assert!(close(spacing(&pts).unwrap(), (1.0f64 / 3.0).sqrt()));
    }

    #[test]
    fn spacing_normalized_cases() {
        // Time range 3 -> [0, 1/3, 1]; cost constant -> dropped.
        let pts = [[0.0, 7.0, 0.0], [1.0, 7.0, 0.0], [3.0, 7.0, 0.0]];
        let (ideal, nadir) = ideal_nadir(&pts).unwrap();
        let s = spacing_normalized(&pts, &ideal, &nadir).unwrap();
        assert!(close(s, (1.0f64 / 3.0).sqrt() / 3.0));
        assert_eq!(spacing_normalized(&pts[..1], &ideal, &nadir), None);
    }

    #[test]
    fn reference_set_is_nondominated_union() {
        let a = [[1.0, 2.0, 1.0], [3.0, 3.0, 3.0]];
        let b = [[2.0, 1.0, 1.0], [1.0, 2.0, 1.0], [0.5, 5.0, 2.0]];
        let r = reference_set(&[&a, &b]);
        assert_eq!(r, vec![[1.0, 2.0, 1.0], [2.0, 1.0, 1.0], [0.5, 5.0, 2.0]]);
        assert_eq!(ideal_nadir(&r), Some(([0.5, 1.0, 1.0], [2.0, 5.0, 2.0])));
        assert_eq!(ideal_nadir(&[]), None);
    }

    #[test]
    fn report_computes_everything_and_serializes() {
        let a: Vec<Point> = vec![[1.0, 2.0, 1.0], [3.0, 3.0, 3.0]];
        let b: Vec<Point> = vec![[2.0, 1.0, 1.0], [1.0, 2.0, 1.0]];
        let empty: Vec<Point> = vec![];
        let rep = MetricsReport::compute(&[("a", &a), ("b", &b), ("none", &empty)], None);
        assert!(!rep.reference_is_true_front);
        assert_eq!(rep.reference_size, 2);
        // a's [3,3,3] is dominated inside a and dropped.
        assert_eq!(rep.fronts[0].size, 1);
        assert_eq!(rep.fronts[0].error_ratio, Some(0.0));
        assert_eq!(rep.fronts[1].error_ratio, Some(0.0));
        assert_eq!(rep.fronts[2].error_ratio, None);
        assert_eq!(rep.fronts[2].hypervolume, Some(0.0));
        assert_eq!(rep.coverage[0][1], Some(0.5));
        assert_eq!(rep.coverage[1][0], Some(1.0));
        assert_eq!(rep.coverage[0][0], Some(1.0));
        assert_eq!(rep.coverage[0][2], None);
        assert_eq!(rep.coverage[2][0], Some(0.0));
        let json = serde_json::to_string(&rep).unwrap();
        let back: MetricsReport = serde_json::from_str(&json).unwrap();
        assert_eq!(back, rep);
        // True front given.
        let truth: Vec<Point> = vec![[0.0, 0.0, 1.0]];
        let rep = MetricsReport::compute(&[("a", &a)], Some(&truth));
        assert!(rep.reference_is_true_front);
        assert_eq!(rep.fronts[0].error_ratio, Some(1.0));
    }

    fn grid_point() -> impl Strategy<Value = Point> {
        (0u8..6, 0u8..6, 0u8..6)
            .prop_map(|(a, b, c)| [a as f64 / 5.0, b as f64 / 5.0, c as f64 / 5.0])
    }

    fn float_point() -> impl Strategy<Value = Point> {
        (0.0..1.05f64, 0.0..1.05f64, 0.0..1.05f64).prop_map(|(a, b, c)| [a, b, c])
    }

    fn any_point() -> impl Strategy<Value = Point> {
        prop_oneof![grid_point(), float_point()]
    }

    fn raw_point() -> impl Strategy<Value = Point> {
        (0.0..500.0f64, 0.0..50.0f64, 1u8..10).prop_map(|(a, b, c)| [a, b, c as f64])
    }

    proptest! {
        #[test]
        fn hv_equals_exact_checks(pts in prop::collection::vec(any_point(), 0..9)) {
            let hv = hypervolume(&pts, &Z, &ONE);
            prop_assert!((hv - hv_inclusion_exclusion(&pts)).abs() < 1e-9);
            prop_assert!((hv - hv_grid(&pts)).abs() < 1e-9);
        }

        #[test]
        fn hv_equals_grid_on_larger_sets(pts in prop::collection::vec(any_point(), 0..40)) {
            prop_assert!((hypervolume(&pts, &Z, &ONE) - hv_grid(&pts)).abs() < 1e-9);
        }

        #[test]
        fn hv_invariant_under_permutation_and_duplicates(
            pts in prop::collection::vec(raw_point(), 1..30),
            seed in any::<u64>(),
        ) {
            let (ideal, nadir) = ideal_nadir(&pts).unwrap();
            let hv = hypervolume(&pts, &ideal, &nadir);
            let mut shuffled = pts.clone();
            // Deterministic shuffle from the seed.
            let mut s = seed | 1;
            for i in (1..shuffled.len()).rev() {
                s ^= s << 13; s ^= s >> 7; s ^= s << 17;
                shuffled.swap(i, (s % (i as u64 + 1)) as usize);
            }
            let mut doubled = shuffled.clone();
            doubled.extend_from_slice(&pts);
            prop_assert!((hypervolume(&shuffled, &ideal, &nadir) - hv).abs() < 1e-9);
            prop_assert!((hypervolume(&doubled, &ideal, &nadir) - hv).abs() < 1e-9);
        }

        #[test]
        fn hv_dominated_point_changes_nothing(
            pts in prop::collection::vec(raw_point(), 1..30),
            pick in any::<prop::sample::Index>(),
            delta in (0.0..10.0f64, 0.0..10.0f64, 0u8..3),
        ) {
            let (ideal, nadir) = ideal_nadir(&pts).unwrap();
            let hv = hypervolume(&pts, &ideal, &nadir);
            let base = pts[pick.index(pts.len())];
            let worse = [base[0] + delta.0, base[1] + delta.1, base[2] + delta.2 as f64];
            let mut more = pts.clone();
            more.push(worse);
            prop_assert!((hypervolume(&more, &ideal, &nadir) - hv).abs() < 1e-9);
        }

        #[test]
        fn hv_adding_points_never_decreases_and_is_bounded(
            pts in prop::collection::vec(raw_point(), 1..30),
            extra in raw_point(),
        ) {
            let mut all = pts.clone();
            all.push(extra);
            let (ideal, nadir) = ideal_nadir(&all).unwrap();
            let before = hypervolume(&pts, &ideal, &nadir);
            let after = hypervolume(&all, &ideal, &nadir);
            prop_assert!(after >= before - 1e-12);
            let bound = HV_REFERENCE.powi(3);
            let own = hypervolume_against(&pts, &pts).unwrap();
            prop_assert!((0.0..=bound + 1e-12).contains(&own));
            prop_assert!(after <= bound + 1e-12);
        }

        #[test]
        fn hv_monotone_under_coverage(
            a in prop::collection::vec(raw_point(), 1..20),
            b in prop::collection::vec(raw_point(), 1..20),
        ) {
            let r = reference_set(&[&a, &b]);
            let (ideal, nadir) = ideal_nadir(&r).unwrap();
            // The reference set covers everything, so its HV is the largest.
            let hr = hypervolume(&r, &ideal, &nadir);
            prop_assert!(hr >= hypervolume(&a, &ideal, &nadir) - 1e-9);
            prop_assert!(hr >= hypervolume(&b, &ideal, &nadir) - 1e-9);
            if set_coverage(&a, &b) == Some(1.0) {
                prop_assert!(hypervolume(&a, &ideal, &nadir) >= hypervolume(&b, &ideal, &nadir) - 1e-9);
            }
            // The union's HV equals the reference set's (dominated points add nothing).
            let mut union = a.clone();
            union.extend_from_slice(&b);
            prop_assert!((hypervolume(&union, &ideal, &nadir) - hr).abs() < 1e-9);
        }

        #[test]
        fn coverage_and_error_ratio_identities(
            a in prop::collection::vec(raw_point(), 1..20),
            b in prop::collection::vec(raw_point(), 0..20),
        ) {
            prop_assert_eq!(set_coverage(&a, &a), Some(1.0));
            let r = reference_set(&[&a, &b]);
            prop_assert_eq!(error_ratio(&r, &r), Some(0.0));
            prop_assert_eq!(set_coverage(&r, &a), Some(1.0));
            let e = error_ratio(&a, &r).unwrap();
            prop_assert!((0.0..=1.0).contains(&e));
        }
    }
}
