use super::spea2::{kth_smallest, Truncation};
use super::strategy::DomMatrix;
use super::*;
use crate::core::model::{LocationalConstraint, Relation, Robot, SubTask, Task};
use crate::core::optimizer::{run, NoObserver, Stop};
use crate::core::pareto::{dominates, nondominated, same_point, weakly_dominates, Point};
use crate::core::problem::{compare, Cmp};
use crate::core::problem::{FeasibilityWeights, Problem, Scratch};
use rand::SeedableRng;

fn ev(point: Point, feasible: bool, p_feas: f64) -> Evaluation {
    Evaluation {
        point,
        sat_t: if feasible { 1.0 } else { p_feas },
        sat_c: 1.0,
        p_feas: if feasible { 1.0 } else { p_feas },
        feasible,
    }
}

fn feas(point: Point) -> Evaluation {
    ev(point, true, 1.0)
}

/// `m` random evaluations: objective `k` drawn by `value(rng, k)`, feasible
/// with probability `feasible`, else with `P_feas` one of `levels` steps.
fn random_evals(
    rng: &mut rand_pcg::Pcg64,
    m: usize,
    value: impl Fn(&mut rand_pcg::Pcg64, usize) -> f64,
    feasible: f64,
    levels: i32,
) -> Vec<Evaluation> {
    use rand::Rng;
    (0..m)
        .map(|_| {
            let p = [value(rng, 0), value(rng, 1), value(rng, 2)];
            if rng.gen_bool(feasible) {
                feas(p)
            } else {
                ev(p, false, rng.gen_range(0..levels) as f64 / levels as f64)
            }
        })
        .collect()
}

/// A random problem in the spec generator's style (3 + 3 kinds, 3 sub-tasks,
/// `same` constraints s_k = a_k).
fn random_problem(n: usize, demand: u32, max_robots: usize, seed: u64) -> Problem {
    use rand::Rng;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let caps = |rng: &mut rand_pcg::Pcg64| (0..3).map(|_| rng.gen_range(0..=3) as f64).collect();
    let robots: Vec<Robot> = (0..n)
        .map(|i| Robot {
            id: format!("r{i}"),
            sensing: caps(&mut rng),
            actuating: caps(&mut rng),
            battery: 1.0,
            speed: rng.gen_range(0.5..2.0),
            cost: rng.gen_range(1.0..10.0),
            position: [rng.gen_range(0.0..1000.0), rng.gen_range(0.0..1000.0), 0.0],
        })
        .collect();
    let subtasks = (0..3)
        .map(|k| SubTask {
            name: format!("s{k}"),
            sensing: (0..3).map(|_| rng.gen_range(1..=demand) as f64).collect(),
            actuating: (0..3).map(|_| rng.gen_range(1..=demand) as f64).collect(),
        })
        .collect();
    let task = Task {
        target: [rng.gen_range(0.0..1000.0), rng.gen_range(0.0..1000.0), 0.0],
        subtasks,
        locational_constraints: (0..3)
            .map(|k| LocationalConstraint {
                sensor: k,
                actuator: k,
                relation: Relation::Same,
            })
            .collect(),
        max_robots,
        ..Task::for_tests(&[])
    };
    let idx: Vec<usize> = (0..n).collect();
    Problem::new(&robots, &idx, &task, FeasibilityWeights::default())
}

/// The true front of a small problem by enumerating all subsets.
fn brute_front(p: &Problem) -> Vec<Point> {
    let n = p.len();
    let mut sc = Scratch::default();
    let mut pts = Vec::new();
    let mut members = Vec::new();
    for mask in 1u32..(1 << n) {
        members.clear();
        members.extend((0..n as u32).filter(|&j| mask & (1 << j) != 0));
        let e = p.evaluate(&members, &mut sc);
        if e.feasible {
            pts.push(e.point);
        }
    }
    nondominated(&pts)
}

#[test]
fn constrained_fronts_by_hand() {
    let evals = [
        feas([1.0, 1.0, 1.0]),           // 0: front 0
        ev([0.0, 0.0, 0.0], false, 0.8), // 1: infeasible, best P_feas
        feas([2.0, 2.0, 2.0]),           // 2: dominated by 0
        feas([0.0, 3.0, 1.0]),           // 3: front 0
        ev([0.0, 0.0, 0.0], false, 0.5), // 4: worst
        ev([9.0, 9.0, 9.0], false, 0.8), // 5: ties with 1
        feas([3.0, 3.0, 3.0]),           // 6: dominated by 2
    ];
    let fronts = constrained_fronts(&evals);
    assert_eq!(
        fronts,
        vec![vec![0, 3], vec![2], vec![6], vec![1, 5], vec![4]]
    );
}

#[test]
fn constrained_fronts_match_definition() {
    use rand::Rng;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
    for _ in 0..200 {
        let m = rng.gen_range(1..25);
        let evals = random_evals(&mut rng, m, |r, _| r.gen_range(0..4) as f64, 0.6, 4);
        let fronts = constrained_fronts(&evals);
        let mut rank = vec![usize::MAX; m];
        for (f, fr) in fronts.iter().enumerate() {
            for &i in fr {
                assert_eq!(rank[i], usize::MAX);
                rank[i] = f;
            }
        }
        // Each individual: not dominated within its own or later fronts, and
        // (rank > 0) dominated by someone of the previous front.
        for i in 0..m {
            assert_ne!(rank[i], usize::MAX);
            for j in 0..m {
                if compare(&evals[j], &evals[i]) == Cmp::First {
                    assert!(rank[j] < rank[i]);
                }
            }
            if rank[i] > 0 {
                assert!(fronts[rank[i] - 1]
                    .iter()
                    .any(|&j| compare(&evals[j], &evals[i]) == Cmp::First));
            }
        }
    }
}

#[test]
fn dominance_matrix_equals_compare() {
    use rand::Rng;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(21);
    // Values within the equality tolerance of each other on purpose.
    let vals = [
        0.0,
        1.0,
        1.0 + 1e-12,
        2.0,
        1e6,
        1e6 * (1.0 + 1e-12),
        1e6 + 1.0,
    ];
    let mut dom = DomMatrix::default();
    for _ in 0..300 {
        let m = rng.gen_range(1..90);
        let evals = random_evals(&mut rng, m, |r, _| vals[r.gen_range(0..vals.len())], 0.5, 3);
        dom.build(&evals);
        for i in 0..m {
            for j in 0..m {
                let bit = dom.row(i)[j / 64] >> (j % 64) & 1 == 1;
                let want = i != j && compare(&evals[i], &evals[j]) == Cmp::First;
                assert_eq!(bit, want, "{:?} {:?}", evals[i], evals[j]);
            }
        }
    }
}

#[test]
fn kth_smallest_matches_sort() {
    use rand::Rng;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(8);
    let mut buf = Vec::new();
    for _ in 0..500 {
        let len = rng.gen_range(2..60);
        let row: Vec<f64> = (0..len).map(|_| rng.gen_range(0..10) as f64).collect();
        let skip = rng.gen_range(0..len);
        let k = rng.gen_range(1..len);
        let mut others: Vec<f64> = (0..len).filter(|&j| j != skip).map(|j| row[j]).collect();
        others.sort_by(f64::total_cmp);
        assert_eq!(kth_smallest(&row, skip, k, &mut buf), others[k - 1]);
    }
}

#[test]
fn crowding_by_hand() {
    // Third objective constant: contributes nothing, no infinite boundary.
    let evals = [
        feas([0.0, 4.0, 1.0]),
        feas([1.0, 2.0, 1.0]),
        feas([3.0, 1.0, 1.0]),
        feas([4.0, 0.0, 1.0]),
    ];
    let cd = crowding_distance(&evals, &[0, 1, 2, 3]);
    assert_eq!(cd[0], f64::INFINITY);
    assert_eq!(cd[3], f64::INFINITY);
    // p1: time (3 - 0) / 4 + cost (4 - 1) / 4; p2: (4 - 1) / 4 + (2 - 0) / 4.
    assert!((cd[1] - 1.5).abs() < 1e-12, "{cd:?}");
    assert!((cd[2] - 1.25).abs() < 1e-12, "{cd:?}");
    // Sub-front (indices 1 and 3 only): two individuals, both infinite.
    assert_eq!(crowding_distance(&evals, &[1, 3]), vec![f64::INFINITY; 2]);
}

#[test]
fn nsga2_survival_keeps_best_front_then_crowding() {
    let evals = [
        feas([0.0, 4.0, 1.0]),
        feas([1.0, 2.0, 1.0]),
        feas([3.0, 1.0, 1.0]),
        feas([4.0, 0.0, 1.0]),
        feas([5.0, 5.0, 5.0]),
        ev([0.0, 0.0, 0.0], false, 0.9),
    ];
    let (mut s, mut k) = (Vec::new(), Vec::new());
    let mut n = Nsga2::default();
    n.survive(&evals, 3, (&mut s, &mut k));
    // Front 0 = {0, 1, 2, 3}; the two boundaries and p1 (1.5 > 1.25).
    assert_eq!(s, vec![0, 3, 1]);
    assert_eq!(k[0], [0.0, f64::NEG_INFINITY]);
    assert!((k[2][1] + 1.5).abs() < 1e-12);
    n.survive(&evals, 6, (&mut s, &mut k));
    assert_eq!(s, vec![0, 1, 2, 3, 4, 5]);
    assert_eq!(k[4][0], 1.0);
    assert_eq!(k[5][0], 2.0, "infeasible after every feasible front");
}

#[test]
fn spea2_strength_and_raw_by_hand() {
    // a, e mutually non-dominated; b dominated by both; d infeasible.
    let evals = [
        feas([1.0, 2.0, 1.0]),
        feas([2.0, 1.0, 1.0]),
        feas([3.0, 3.0, 1.0]),
        ev([0.0, 0.0, 0.0], false, 0.5),
    ];
    let f = spea2_fitness(&evals);
    assert_eq!(f.strength, vec![2, 2, 1, 0]);
    assert_eq!(f.raw, vec![0, 0, 4, 5]);
    for i in 0..4 {
        let d = f.fitness[i] - f.raw[i] as f64;
        assert!(d > 0.0 && d <= 0.5);
    }
}

#[test]
fn spea2_fitness_by_hand() {
    // A chain a > b > c (feasible) and d infeasible at the origin. Each
    // objective has range 3; scaled, the points are (1/3, 2/3, 1, 0) * (1,1,1).
    let evals = [
        feas([1.0, 1.0, 1.0]),
        feas([2.0, 2.0, 2.0]),
        feas([3.0, 3.0, 3.0]),
        ev([0.0, 0.0, 0.0], false, 0.5),
    ];
    let f = spea2_fitness(&evals);
    assert_eq!(f.strength, vec![3, 2, 1, 0]);
    assert_eq!(f.raw, vec![0, 3, 5, 6]);
    // k = 2. Distances are multiples of s = sqrt(3)/3: a: (1, 1, 2) s,
    // b: (1, 1, 2) s, c: (1, 2, 3) s, d: (1, 2, 3) s.
    let s = 3f64.sqrt() / 3.0;
    let want = [
        1.0 / (s + 2.0),
        3.0 + 1.0 / (s + 2.0),
        5.0 + 1.0 / (2.0 * s + 2.0),
        6.0 + 1.0 / (2.0 * s + 2.0),
    ];
    for (got, want) in f.fitness.iter().zip(want) {
        assert!((got - want).abs() < 1e-12, "{:?}", f.fitness);
    }
}

#[test]
fn spea2_truncation_keeps_extremes() {
    // Non-dominated points on a line: x = 0, 1, 2, 2.1, 3.
    let xs = [0.0, 1.0, 2.0, 2.1, 3.0];
    let evals: Vec<Evaluation> = xs.iter().map(|&x| feas([x, 3.0 - x, 1.0])).collect();
    let (mut s, mut k) = (Vec::new(), Vec::new());
    let mut sp = Spea2::default();
    // 2 and 2.1 tie on the nearest distance; 2.1's second nearest (0.9 to 3)
    // is smaller than 2's (1 to 1), so 2.1 goes.
    sp.survive(&evals, 4, (&mut s, &mut k));
    assert_eq!(s, vec![0, 1, 2, 4]);
    sp.survive(&evals, 2, (&mut s, &mut k));
    assert_eq!(s, vec![0, 4], "extremes kept");
    // Fewer non-dominated than the archive: filled by fitness.
    let mut evals2 = evals.clone();
    evals2.push(feas([5.0, 5.0, 5.0]));
    evals2.push(ev([0.0, 0.0, 0.0], false, 0.1));
    sp.survive(&evals2, 6, (&mut s, &mut k));
    assert_eq!(s, vec![0, 1, 2, 3, 4, 5]);
    assert_eq!(k.len(), 6);
}

#[test]
fn spea2_survival_matches_definition() {
    use rand::Rng;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(17);
    let mut sp = Spea2::default();
    let (mut s, mut k) = (Vec::new(), Vec::new());
    for _ in 0..300 {
        let m = rng.gen_range(1..40);
        let top = [6, 6, 3];
        let evals = random_evals(&mut rng, m, |r, k| r.gen_range(0..top[k]) as f64, 0.7, 3);
        let keep = rng.gen_range(1..=m);
        let f = spea2_fitness(&evals);
        let nd: Vec<usize> = (0..m).filter(|&i| f.raw[i] == 0).collect();
        sp.survive(&evals, keep, (&mut s, &mut k));
        assert_eq!(s.len(), keep);
        for (&i, key) in s.iter().zip(&k) {
            assert_eq!(key[0], f.fitness[i]);
        }
        if nd.len() <= keep {
            let mut order: Vec<usize> = (0..m).collect();
            order.sort_by(|&x, &y| f.fitness[x].total_cmp(&f.fitness[y]).then(x.cmp(&y)));
            let mut want = order[..keep].to_vec();
            want.sort_unstable();
            let mut got = s.clone();
            got.sort_unstable();
            assert_eq!(got, want);
        } else {
            assert!(s.iter().all(|i| nd.contains(i)));
        }
    }
}

#[test]
fn truncation_matches_naive_lexicographic_rule() {
    use rand::Rng;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
    for _ in 0..100 {
        let c = rng.gen_range(2..20);
        // Integer coordinates give plenty of exact ties.
        let pts: Vec<[f64; 2]> = (0..c)
            .map(|_| [rng.gen_range(0..5) as f64, rng.gen_range(0..5) as f64])
            .collect();
        let dist: Vec<f64> = (0..c * c)
            .map(|x| {
                let (a, b) = (x / c, x % c);
                (pts[a][0] - pts[b][0]).powi(2) + (pts[a][1] - pts[b][1]).powi(2)
            })
            .collect();
        let keep = rng.gen_range(1..=c);
        let cand: Vec<usize> = (0..c).collect();
        let mut out = Vec::new();
        Truncation::default().run(&dist, c, &cand, keep, &mut out);
        // Naive: recompute every sorted list every time.
        let mut alive: Vec<usize> = (0..c).collect();
        while alive.len() > keep {
            let lists: Vec<Vec<f64>> = alive
                .iter()
                .map(|&a| {
                    let mut l: Vec<f64> = alive
                        .iter()
                        .filter(|&&b| b != a)
                        .map(|&b| dist[a * c + b])
                        .collect();
                    l.sort_by(f64::total_cmp);
                    l
                })
                .collect();
            let mut best = 0;
            for t in 1..alive.len() {
                if lists[t] < lists[best] {
                    best = t;
                }
            }
            alive.remove(best);
        }
        assert_eq!(out, alive);
    }
}

#[test]
fn operators() {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
    let words = 3;
    let mut bits = vec![0u64; 4 * words];
    bits[0] = 0b1011;
    bits[2] = 1 << 40;
    bits[words] = 0b0110;
    bits[words + 1] = u64::MAX;
    let clone = uniform_crossover(&mut bits, words, 0, 1, 2, Some(3), &mut rng);
    for i in 0..words {
        let (x, y, c1, c2) = (
            bits[i],
            bits[words + i],
            bits[2 * words + i],
            bits[3 * words + i],
        );
        assert_eq!(c1 | c2, x | y);
        assert_eq!(c1 & c2, x & y);
        assert_eq!(c1 ^ c2, x ^ y);
    }
    assert!(!clone, "66 differing bits all going one way is unlikely");
    let same = bits[..words].to_vec();
    bits[words..2 * words].copy_from_slice(&same);
    assert!(uniform_crossover(&mut bits, words, 0, 1, 2, None, &mut rng));
    // Mutation always changes something and stays within n bits.
    let n = 150;
    let ln_q = (1.0 - 1.0 / n as f64).ln();
    for _ in 0..200 {
        let mut row = vec![0u64; words];
        mutate(&mut row, n, ln_q, &mut rng);
        let ones: u32 = row.iter().map(|w| w.count_ones()).sum();
        assert!(ones >= 1);
        assert_eq!(row[2] >> (n - 128), 0);
    }
    let mut m = Vec::new();
    bits_to_members(&[0b101, 0, 1 << 63], &mut m);
    assert_eq!(m, vec![0, 2, 191]);
}

fn archive_of(
    p: &Problem,
    opt: &mut dyn Optimizer,
    iters: usize,
    seed: u64,
) -> Vec<(Vec<u32>, Point)> {
    let r = run(p, opt, Stop::iterations(iters), seed, &mut NoObserver);
    r.archive
        .entries()
        .iter()
        .map(|e| (e.members.clone(), e.eval.point))
        .collect()
}

#[test]
fn names_and_constructors() {
    let g = Genetic::nsga2(10, Init::Uniform);
    assert_eq!(g.name(), "nsga2");
    assert_eq!(g.params(), &GeneticParams::default());
    let s = Genetic::spea2(10, Init::Uniform).with_params(GeneticParams {
        crossover_prob: 0.5,
        mutation_prob: 0.2,
        tournament: 3,
    });
    assert_eq!(s.name(), "spea2");
    assert_eq!(s.params().tournament, 3);
    assert_eq!(s.population(), 10);
}

#[test]
fn same_seed_same_archive() {
    let p = random_problem(40, 1, 40, 9);
    for sparse in [false, true] {
        let init = if sparse {
            Init::Sparse { density: 0.2 }
        } else {
            Init::Uniform
        };
        let a = archive_of(&p, &mut Genetic::nsga2(20, init), 15, 4);
        let b = archive_of(&p, &mut Genetic::nsga2(20, init), 15, 4);
        assert!(!a.is_empty());
        assert_eq!(a, b);
        let a = archive_of(&p, &mut Genetic::spea2(20, init), 15, 4);
        let b = archive_of(&p, &mut Genetic::spea2(20, init), 15, 4);
        assert!(!a.is_empty());
        assert_eq!(a, b);
        let c = archive_of(&p, &mut Genetic::spea2(20, init), 15, 5);
        assert_ne!(a, c, "another seed, another run");
    }
}

#[test]
fn evaluation_budget_is_exact() {
    let p = random_problem(30, 1, 30, 2);
    for (pop, iters) in [(10, 7), (7, 5), (1, 3), (2, 4)] {
        for spea in [false, true] {
            let mut opt: Box<dyn Optimizer> = if spea {
                Box::new(Genetic::spea2(pop, Init::Sparse { density: 0.3 }))
            } else {
                Box::new(Genetic::nsga2(pop, Init::Uniform))
            };
            let r = run(
                &p,
                opt.as_mut(),
                Stop::iterations(iters),
                1,
                &mut NoObserver,
            );
            assert_eq!(
                r.evaluations,
                (pop * (iters + 1)) as u64,
                "{pop} {iters} {spea}"
            );
            assert_eq!(r.iterations, iters);
        }
    }
    // Zero population: nothing evaluated, no panic.
    let r = run(
        &p,
        &mut Genetic::nsga2(0, Init::Uniform),
        Stop::iterations(3),
        1,
        &mut NoObserver,
    );
    assert_eq!(r.evaluations, 0);
}

#[test]
fn parents_are_the_survivors() {
    let p = random_problem(30, 1, 30, 2);
    let mut g = Genetic::spea2(12, Init::Uniform);
    run(&p, &mut g, Stop::iterations(5), 3, &mut NoObserver);
    let mut sc = Scratch::default();
    let mut count = 0;
    for (m, e) in g.parents() {
        assert!(m.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(&p.evaluate(m, &mut sc), e);
        count += 1;
    }
    assert_eq!(count, 12);
}

#[test]
fn finds_feasible_fronts_on_small_problems() {
    // Per algorithm (NSGA-II, SPEA-II): archive points, points on the true
    // front, runs with at least one true-front point.
    let (mut total, mut on, mut hit) = ([0usize; 2], [0usize; 2], [0usize; 2]);
    let mut checked = 0;
    for seed in 0..20u64 {
        let p = random_problem(12, 1, 12, seed);
        let truth = brute_front(&p);
        if truth.is_empty() {
            continue;
        }
        checked += 1;
        let mut sc = Scratch::default();
        for spea in [false, true] {
            let mut opt: Box<dyn Optimizer> = if spea {
                Box::new(Genetic::spea2(20, Init::Uniform))
            } else {
                Box::new(Genetic::nsga2(20, Init::Uniform))
            };
            let r = run(
                &p,
                opt.as_mut(),
                Stop::iterations(30),
                seed,
                &mut NoObserver,
            );
            let entries = r.archive.entries();
            assert!(
                !entries.is_empty(),
                "seed {seed} spea {spea}: nothing feasible found"
            );
            for e in entries {
                let again = p.evaluate(&e.members, &mut sc);
                assert!(again.feasible);
                assert_eq!(again.point, e.eval.point);
                assert!(truth.iter().any(|t| weakly_dominates(t, &e.eval.point)));
                for f in entries {
                    assert!(!dominates(&f.eval.point, &e.eval.point));
                }
            }
            let on_front = entries
                .iter()
                .filter(|e| truth.iter().any(|t| same_point(t, &e.eval.point)))
                .count();
            let k = usize::from(spea);
            total[k] += entries.len();
            on[k] += on_front;
            hit[k] += usize::from(on_front > 0);
        }
    }
    assert!(checked >= 10, "only {checked} feasible instances");
    for k in 0..2 {
        // Error ratio at most 20%, and the true front reached in 90% of runs.
        assert!(on[k] as f64 >= 0.8 * total[k] as f64, "{on:?} of {total:?}");
        assert!(
            hit[k] as f64 >= 0.9 * checked as f64,
            "{hit:?} of {checked}"
        );
    }
}
