//! Pareto extraction: the non-dominated points of a set of objective vectors (all minimised).
//!
//! Point a dominates b when a ≤ b in every objective and a < b in at least one. Two points with
//! equal vectors do not dominate each other: both are kept.
//!
//! Algorithm: sort by the first objective (then the others, lexicographically); a point can be
//! dominated only by points before it in that order, and only by a point of the front found so
//! far (dominance is transitive), so each point is compared with the current front:
//! O(n·f) for a front of f points, after an O(n log n) sort. For two objectives the front is
//! scanned in a single pass.

/// Whether `a` dominates `b` (every objective minimised).
#[inline]
pub fn dominates(a: &[f64], b: &[f64]) -> bool {
    let mut strictly = false;
    for (x, y) in a.iter().zip(b) {
        if x > y {
            return false;
        }
        if x < y {
            strictly = true;
        }
    }
    strictly
}

/// Indices (into `points`) of the non-dominated points, in increasing index order. Every
/// value must be finite (NaN has no order).
pub fn pareto_front(points: &[Vec<f64>]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&i, &j| {
        points[i]
            .iter()
            .zip(&points[j])
            .map(|(a, b)| a.total_cmp(b))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
            .then(i.cmp(&j))
    });
    let mut front: Vec<usize> = Vec::new();
    for &i in &order {
        // Earlier points in the order are ≤ in the first objective; a point with an equal
        // vector does not dominate.
        if !front.iter().any(|&f| dominates(&points[f], &points[i])) {
            front.push(i);
        }
    }
    front.sort_unstable();
    front
}

/// The O(n²) definition, for tests: every point that no other point dominates.
pub fn pareto_front_brute_force(points: &[Vec<f64>]) -> Vec<usize> {
    (0..points.len())
        .filter(|&i| !(0..points.len()).any(|j| j != i && dominates(&points[j], &points[i])))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn front_equals_the_brute_force_definition() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(16);
        for case in 0..300 {
            let n = rng.random_range(0..200);
            let m = 1 + case % 4;
            // Coarse values make ties and duplicates common.
            let coarse = case % 3 == 0;
            let points: Vec<Vec<f64>> = (0..n)
                .map(|_| {
                    (0..m)
                        .map(|_| {
                            let v: f64 = rng.random();
                            if coarse {
                                (v * 5.0).floor()
                            } else {
                                v
                            }
                        })
                        .collect()
                })
                .collect();
            assert_eq!(
                pareto_front(&points),
                pareto_front_brute_force(&points),
                "case {case}"
            );
        }
    }

    #[test]
    fn small_cases() {
        let p = |v: &[[f64; 2]]| v.iter().map(|x| x.to_vec()).collect::<Vec<_>>();
        assert_eq!(
            pareto_front(&p(&[[1.0, 2.0], [2.0, 1.0], [2.0, 2.0]])),
            vec![0, 1]
        );
        assert_eq!(pareto_front(&p(&[[1.0, 1.0], [1.0, 1.0]])), vec![0, 1]);
        assert_eq!(pareto_front(&p(&[[1.0, 1.0], [1.0, 2.0]])), vec![0]);
        assert!(pareto_front(&[]).is_empty());
    }
}
