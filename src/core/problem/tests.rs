use super::*;
use crate::core::model::LocationalConstraint;

pub(crate) fn robot(
    id: &str,
    s: [f64; 2],
    a: [f64; 2],
    pos: [f64; 3],
    speed: f64,
    cost: f64,
) -> Robot {
    Robot {
        id: id.into(),
        sensing: s.to_vec(),
        actuating: a.to_vec(),
        battery: 1.0,
        speed,
        cost,
        position: pos,
    }
}

fn task(s: [f64; 2], a: [f64; 2], lc: Vec<LocationalConstraint>) -> Task {
    Task {
        locational_constraints: lc,
        ..Task::for_tests(&[("x", &s, &a)])
    }
}

fn problem(robots: &[Robot], t: &Task) -> Problem {
    let idx: Vec<usize> = (0..robots.len()).collect();
    Problem::new(robots, &idx, t, FeasibilityWeights::default())
}

#[test]
fn bit_planes_give_the_row_by_row_sums() {
    use crate::core::generate::generate;
    use rand::{Rng, SeedableRng};
    let sc = generate(700, 3, 4);
    let idx: Vec<usize> = (0..sc.robots.len()).collect();
    let p = Problem::new(&sc.robots, &idx, &sc.task, FeasibilityWeights::default());
    let planes = Planes::new(&p.ext, p.ew, p.len());
    let planes = planes
        .as_ref()
        .expect("the generator's capabilities are small integers");
    let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
    for density in [0.02, 0.3, 0.9, 1.0] {
        let members: Vec<u32> = (0..p.len() as u32)
            .filter(|_| rng.gen::<f64>() < density)
            .collect();
        let (mut a, mut b) = (vec![0.5; p.ext_width()], vec![0.5; p.ext_width()]);
        planes.add(&members, &mut a);
        p.add_rows_gather(&members, &mut b);
        assert_eq!(a, b, "density {density}");
        assert!(a.iter().any(|&x| x > 0.5));
    }
    // Not integers: no planes, and add_rows still sums row by row.
    let mut robots = sc.robots.clone();
    robots[5].sensing[0] = 0.25;
    let q = Problem::new(&robots, &idx, &sc.task, FeasibilityWeights::default());
    assert!(Planes::new(&q.ext, q.ew, q.len()).is_none());
    let all: Vec<u32> = (0..q.len() as u32).collect();
    let mut s = vec![0.0; q.ext_width()];
    q.add_rows(&all, &mut s);
    let direct: f64 = robots.iter().map(|r| r.sensing[0]).sum();
    assert_eq!(s[0], direct);
}

#[test]
fn objectives_by_hand() {
    // r0: 30 m at 1.5 m/s = 20 s; r1: 50 m (3-4-5 scaled) at 2 m/s = 25 s.
    let robots = vec![
        robot("r0", [1.0, 0.0], [0.0, 0.0], [30.0, 0.0, 0.0], 1.5, 4.0),
        robot("r1", [0.0, 1.0], [0.0, 0.0], [30.0, 40.0, 0.0], 2.0, 2.5),
    ];
    let p = problem(&robots, &task([1.0, 1.0], [0.0, 0.0], vec![]));
    let pt = p.objectives(&[0, 1]);
    assert!((pt[0] - 25.0).abs() < 1e-12);
    assert!((pt[1] - 6.5).abs() < 1e-12);
    assert_eq!(pt[2], 2.0);
    assert!((p.objectives(&[0])[0] - 20.0).abs() < 1e-12);
}

#[test]
fn sat_t_counts_positive_components() {
    let robots = vec![
        robot("r0", [2.0, 0.0], [1.0, 0.0], [0.0; 3], 1.0, 1.0),
        robot("r1", [0.0, 1.0], [0.0, 0.0], [0.0; 3], 1.0, 1.0),
    ];
    // Requirement S = [2, 2], A = [1, 0]: U = 3.
    let p = problem(&robots, &task([2.0, 2.0], [1.0, 0.0], vec![]));
    let mut sc = Scratch::default();
    let e = p.evaluate(&[0], &mut sc);
    assert!((e.sat_t - 2.0 / 3.0).abs() < 1e-12);
    let e = p.evaluate(&[0, 1], &mut sc);
    assert!((e.sat_t - 2.0 / 3.0).abs() < 1e-12, "s2 = 1 < 2");
    assert!(!e.feasible);
    // P_feas = 0.5 * 2/3 + 0.5 * 1 (no constraints).
    assert!((e.p_feas - (0.5 * 2.0 / 3.0 + 0.5)).abs() < 1e-12);
    let e = p.evaluate(&[], &mut sc);
    assert!(!e.feasible);
}

#[test]
fn same_constraint_by_hand() {
    let same = LocationalConstraint {
        sensor: 0,
        actuator: 0,
        relation: Relation::Same,
    };
    // r0 carries both s0 and a0; r1 carries only s0.
    let robots = vec![
        robot("r0", [1.0, 0.0], [2.0, 0.0], [0.0; 3], 1.0, 1.0),
        robot("r1", [3.0, 0.0], [0.0, 0.0], [0.0; 3], 1.0, 1.0),
        robot("r2", [1.0, 0.0], [1.0, 0.0], [0.0; 3], 1.0, 1.0),
    ];
    let p = problem(&robots, &task([2.0, 0.0], [2.0, 0.0], vec![same]));
    let mut sc = Scratch::default();
    // {r0, r1}: sums met (s0 = 4, a0 = 2) but carriers supply only s0 = 1 < 2.
    let e = p.evaluate(&[0, 1], &mut sc);
    assert_eq!(e.sat_t, 1.0);
    assert_eq!(e.sat_c, 0.0);
    assert!(!e.feasible);
    assert!((e.p_feas - 0.5).abs() < 1e-12);
    // {r0, r2}: carriers supply s0 = 2, a0 = 3.
    let e = p.evaluate(&[0, 2], &mut sc);
    assert!(e.feasible);
    assert_eq!(e.p_feas, 1.0);
}

#[test]
fn same_with_zero_side_requirement_is_trivial_on_that_side() {
    let same = LocationalConstraint {
        sensor: 0,
        actuator: 0,
        relation: Relation::Same,
    };
    // Requirement S0 = 1, A0 = 0: carriers must supply s0 = 1; none carries a0.
    let robots = vec![robot("r0", [1.0, 0.0], [0.0, 0.0], [0.0; 3], 1.0, 1.0)];
    let p = problem(&robots, &task([1.0, 0.0], [0.0, 0.0], vec![same]));
    let e = p.evaluate(&[0], &mut Scratch::default());
    assert_eq!(e.sat_c, 0.0, "no carrier of both supplies s0");
}

#[test]
fn different_constraint_by_hand() {
    let diff = LocationalConstraint {
        sensor: 0,
        actuator: 0,
        relation: Relation::Different,
    };
    // Both r0 and r1 carry s0 and a0. Need S0 = 2, A0 = 2.
    let robots = vec![
        robot("r0", [2.0, 0.0], [1.0, 0.0], [0.0; 3], 1.0, 1.0),
        robot("r1", [1.0, 0.0], [2.0, 0.0], [0.0; 3], 1.0, 1.0),
        robot("r2", [3.0, 0.0], [3.0, 0.0], [0.0; 3], 1.0, 1.0),
    ];
    let p = problem(&robots, &task([2.0, 0.0], [2.0, 0.0], vec![diff]));
    let mut sc = Scratch::default();
    // r0 -> sensing side (2), r1 -> actuating side (2): satisfied.
    assert!(p.evaluate(&[0, 1], &mut sc).feasible);
    // r2 alone cannot be on both sides.
    let e = p.evaluate(&[2], &mut sc);
    assert_eq!(e.sat_t, 1.0);
    assert_eq!(e.sat_c, 0.0);
}

#[test]
fn can_split_matches_brute_force() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
    for case in 0..3000 {
        let k = rng.gen_range(0..9);
        let integral = case % 2 == 0;
        let items: Vec<(f64, f64)> = (0..k)
            .map(|_| {
                if integral {
                    (rng.gen_range(1..4) as f64, rng.gen_range(1..4) as f64)
                } else {
                    (rng.gen_range(0.1..3.0), rng.gen_range(0.1..3.0))
                }
            })
            .collect();
        let ns = rng.gen_range(-1.0..8.0f64).round();
        let na = rng.gen_range(-1.0..8.0f64).round();
        let mut brute = false;
        for mask in 0u32..(1 << k) {
            let (mut s, mut a) = (0.0, 0.0);
            for (i, it) in items.iter().enumerate() {
                if mask & (1 << i) != 0 {
                    s += it.0;
                } else {
                    a += it.1;
                }
            }
            if s >= ns - CAP_TOL && a >= na - CAP_TOL {
                brute = true;
                break;
            }
        }
        let mut v = items.clone();
        assert_eq!(can_split(ns, na, &mut v), brute, "{items:?} {ns} {na}");
    }
}

#[test]
fn constraint_domination_rules() {
    let f = |p: Point, feas: bool, pf: f64| Evaluation {
        point: p,
        sat_t: 1.0,
        sat_c: 1.0,
        p_feas: pf,
        feasible: feas,
    };
    let a = f([1.0, 1.0, 1.0], true, 1.0);
    let b = f([2.0, 1.0, 1.0], true, 1.0);
    let c = f([0.0, 0.0, 1.0], false, 0.9);
    let d = f([0.0, 0.0, 1.0], false, 0.5);
    assert_eq!(compare(&a, &b), Cmp::First);
    assert_eq!(compare(&b, &a), Cmp::Second);
    assert_eq!(compare(&b, &c), Cmp::First, "feasible wins");
    assert_eq!(compare(&c, &d), Cmp::First, "higher P_feas wins");
    assert_eq!(compare(&d, &d), Cmp::Neither);
    let e = f([0.5, 2.0, 1.0], true, 1.0);
    assert_eq!(compare(&a, &e), Cmp::Neither);
}

#[test]
fn archive_keeps_nondominated_feasible_once() {
    let f = |p: Point| Evaluation {
        point: p,
        sat_t: 1.0,
        sat_c: 1.0,
        p_feas: 1.0,
        feasible: true,
    };
    let mut a = Archive::new();
    assert!(a.offer(&[0], &f([2.0, 2.0, 1.0])));
    assert!(
        !a.offer(&[1], &f([2.0, 2.0, 1.0])),
        "equal vector kept once"
    );
    assert!(a.offer(&[2], &f([1.0, 3.0, 1.0])));
    assert!(a.offer(&[3], &f([1.0, 1.0, 1.0])), "dominates both");
    assert_eq!(a.len(), 1);
    assert_eq!(a.entries()[0].members, vec![3]);
    let mut inf = f([0.0, 0.0, 0.0]);
    inf.feasible = false;
    inf.p_feas = 0.9;
    assert!(!a.offer(&[4], &inf));
    assert_eq!(a.len(), 1);
}
